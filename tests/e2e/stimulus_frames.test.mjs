// The stimulus page's own frame log: over >= 2 s of flicker, each of the 8
// stimuli's luminance sequence has its stimulus frequency as the dominant frequency (+-0.1 Hz,
// periodogram on a 0.005 Hz grid at the frames' real rAF times) and its maximum is the
// stimulus's peak luminance (255 or 180, as far as sampling at R allows).
import assert from "node:assert/strict";
import { after, before, test } from "node:test";
import { launchBrowser, shot, sleep, startServer, watch } from "./harness.mjs";

const EXPECTED = [
  // index = 2*cls + (low ? 1 : 0): up 7 Hz, right 8 Hz, down 9 Hz, left 12 Hz; 255 / 180
  [7, 255], [7, 180], [8, 255], [8, 180], [9, 255], [9, 180], [12, 255], [12, 180],
];

// Periodogram |sum (x - mean) e^{-i 2 pi f t}|^2 at non-uniform times t (s).
function power(ts, xs, f) {
  const mean = xs.reduce((a, b) => a + b, 0) / xs.length;
  let re = 0;
  let im = 0;
  for (let k = 0; k < ts.length; k++) {
    const ph = 2 * Math.PI * f * ts[k];
    re += (xs[k] - mean) * Math.cos(ph);
    im -= (xs[k] - mean) * Math.sin(ph);
  }
  return re * re + im * im;
}

function dominant(ts, xs, lo = 1, hi = 30, step = 0.005) {
  let best = lo;
  let bestP = -1;
  for (let f = lo; f <= hi; f += step) {
    const p = power(ts, xs, f);
    if (p > bestP) {
      bestP = p;
      best = f;
    }
  }
  return best;
}

// Least-squares c + a cos + b sin at f: the fitted peak c + sqrt(a^2 + b^2).
function fittedPeak(ts, xs, f) {
  let S = [[0, 0, 0], [0, 0, 0], [0, 0, 0]];
  let y = [0, 0, 0];
  for (let k = 0; k < ts.length; k++) {
    const r = [1, Math.cos(2 * Math.PI * f * ts[k]), Math.sin(2 * Math.PI * f * ts[k])];
    for (let i = 0; i < 3; i++) {
      y[i] += r[i] * xs[k];
      for (let j = 0; j < 3; j++) S[i][j] += r[i] * r[j];
    }
  }
  // Solve the 3x3 normal equations by Cramer's rule.
  const det = (m) =>
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
  const D = det(S);
  const sol = [0, 1, 2].map((c) => det(S.map((row, i) => row.map((v, j) => (j === c ? y[i] : v)))) / D);
  return sol[0] + Math.hypot(sol[1], sol[2]);
}

let server;
let browser;
before(async () => {
  server = await startServer();
  browser = await launchBrowser({ webgl: false });
});
after(async () => {
  await browser?.close();
  await server?.stop();
});

test("stimulus frame log: dominant frequency and peak luminance of all 8 stimuli", async () => {
  const problems = [];
  const page = watch(await browser.newPage({ viewport: { width: 1600, height: 900 } }), "stimulus", problems);
  await page.goto(`${server.url}/stimulus`);
  await page.waitForFunction(() => (window.__reachFrameLog?.refreshHz ?? 0) > 0, null, { timeout: 15000 });
  // Collect 3 s of flicker frames (>= 2 s required; longer = a narrower spectral peak).
  await page.waitForFunction(() => {
    const L = window.__reachFrameLog;
    const on = L.t.filter((_, i) => L.flicker[i]);
    return on.length > 10 && on[on.length - 1] - on[0] >= 3000;
  }, null, { timeout: 30000, polling: 250 });
  const log = await page.evaluate(() => {
    const L = window.__reachFrameLog;
    const idx = L.t.map((_, i) => i).filter((i) => L.flicker[i]);
    return { refreshHz: L.refreshHz, dropped: L.dropped, t: idx.map((i) => L.t[i]), lum: idx.map((i) => L.lum[i]) };
  });
  const ts = log.t.map((t) => (t - log.t[0]) / 1000);
  const span = ts[ts.length - 1];
  assert.ok(span >= 2, `frame log spans ${span} s`);
  console.log(`# refresh ${log.refreshHz.toFixed(2)} Hz, ${ts.length} frames over ${span.toFixed(2)} s, ${log.dropped} dropped`);
  const R = log.refreshHz;
  for (const [i, [f, lmax]] of EXPECTED.entries()) {
    const xs = log.lum.map((l) => l[i]);
    const fd = dominant(ts, xs);
    const mx = Math.max(...xs);
    const peak = fittedPeak(ts, xs, f);
    // The largest sample of a sinusoid sampled at R is at most half a sample from its crest.
    const lowestMax = (lmax * (1 + Math.cos((Math.PI * f) / R))) / 2 - 1;
    console.log(`# stimulus ${i}: ${f} Hz / ${lmax}: dominant ${fd.toFixed(3)} Hz, max ${mx}, fitted peak ${peak.toFixed(1)}`);
    assert.ok(Math.abs(fd - f) <= 0.1, `stimulus ${i}: dominant ${fd.toFixed(3)} Hz, expected ${f} +- 0.1`);
    assert.ok(mx <= lmax && mx >= lowestMax, `stimulus ${i}: max ${mx}, expected ${lmax} (>= ${lowestMax.toFixed(1)} when sampled at ${R.toFixed(1)} Hz)`);
    assert.ok(Math.abs(peak - lmax) <= 0.02 * lmax, `stimulus ${i}: fitted peak ${peak.toFixed(1)}, expected ${lmax}`);
    const highestMin = (lmax * (1 - Math.cos((Math.PI * f) / R))) / 2 + 1;
    assert.ok(Math.min(...xs) >= 0 && Math.min(...xs) <= highestMin, `stimulus ${i}: minimum ${Math.min(...xs)}, expected ~0 (<= ${highestMin.toFixed(1)})`);
  }
  const warning = await page.isVisible("[data-testid=refresh-warning]");
  if (R >= 48) assert.equal(warning, false, `a ${R.toFixed(1)} Hz display should show no refresh warning`);
  console.log(`# screenshot ${await shot(page, "stimulus-free-run")}`);
  await sleep(200);
  assert.deepEqual(problems, [], problems.join("\n"));
});

test("a display too slow for the 12 Hz stimulus gets an on-screen warning", async () => {
  const problems = [];
  const page = watch(await browser.newPage({ viewport: { width: 1600, height: 900 } }), "stimulus-slow", problems);
  // CPU throttling makes every frame late: to the page this is a slow display. How slow depends
  // on the machine, so throttle harder until the measured rate is below 2 x 12 Hz; on the way
  // the page may pass through the "fewer than 4 frames per period" band (24-48 Hz), whose
  // warning is checked too when it is seen.
  const cdp = await page.context().newCDPSession(page);
  await page.goto(`${server.url}/stimulus`);
  const readWarning = () =>
    page.evaluate(() => {
      const el = document.querySelector("[data-testid=refresh-warning]");
      return { hz: window.__reachFrameLog.refreshHz, visible: !!el && !el.hidden, text: el ? el.textContent : "" };
    });
  let seen = null;
  for (const rate of [40, 80, 160]) {
    await cdp.send("Emulation.setCPUThrottlingRate", { rate });
    const deadline = Date.now() + 15000;
    while (Date.now() < deadline) {
      const w = await readWarning();
      // The warning is rewritten about once a second from the rate measured then: judge the
      // text by the rate it states, and check that rate against the page's own measurement.
      const m = w.visible ? /refresh ([0-9.]+) Hz/.exec(w.text) : null;
      if (m) {
        const hz = Number(m[1]);
        assert.ok(Math.abs(hz - w.hz) < 0.5 * w.hz + 1, `warning says ${hz} Hz, page measures ${w.hz} Hz`);
        if (hz < 24) { seen = { ...w, hz }; break; }
        assert.ok(hz < 48, `a warning at ${hz} Hz: ${w.text}`);
        assert.match(w.text, /fewer than 4 frames per period at 12 Hz/, `at ${hz} Hz`);
      }
      await sleep(250);
    }
    if (seen) break;
  }
  assert.ok(seen, "CPU throttling up to 160x never brought the measured refresh rate below 24 Hz");
  assert.match(seen.text, /below twice the highest stimulus frequency \(12 Hz\)/, `at ${seen.hz} Hz`);
  await cdp.send("Emulation.setCPUThrottlingRate", { rate: 1 });
  console.log(`# slow display: warning at ${seen.hz.toFixed(1)} Hz`);
  console.log(`# screenshot ${await shot(page, "stimulus-slow-display-warning")}`);
  await page.close();
  assert.deepEqual(problems, [], problems.join("\n"));
});
