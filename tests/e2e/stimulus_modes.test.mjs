// The stimulus screen's two interactive modes against a real server:
// - calibration: the red cue square around the cued stimulus, then all stimuli flicker, with
//   block/trial progress (a real-time calibration, watched through its first trial);
// - pointer as gaze: resting the mouse on the "right" stimulus of a gaze session drives the
//   cursor to the right.
import assert from "node:assert/strict";
import { after, before, test } from "node:test";
import { launchBrowser, shot, signIn, sleep, startServer, watch } from "./harness.mjs";

let server;
let browser;
const problems = [];
before(async () => {
  server = await startServer();
  browser = await launchBrowser({ webgl: false });
  for (const code of ["STIM01", "STIM02"]) {
    const s = await server.api("POST", "/api/v1/subjects", server.admin, { code });
    assert.equal(s.status, 201, s.text);
  }
});
after(async () => {
  await browser?.close();
  await server?.stop();
});

test("calibration mode: cue square, then flicker, with progress", { timeout: 60000 }, async () => {
  const acc = await server.api("POST", "/api/v1/subjects/1/calibrations", server.admin, { source: { kind: "virtual", subject_seed: 2 }, pace: "realtime" });
  assert.equal(acc.status, 202, acc.text);
  const page = watch(await browser.newPage({ viewport: { width: 1600, height: 900 } }), "stimulus-calibration", problems);
  await page.goto(`${server.url}/stimulus?calibration=${acc.json.id}`);
  await signIn(page, server.admin);
  await page.waitForFunction(() => window.__reachStimulus?.cue !== null && window.__reachStimulus?.cue !== undefined, null, { timeout: 20000, polling: 50 });
  const cue = await page.evaluate(() => window.__reachStimulus.cue);
  assert.ok(cue >= 0 && cue <= 7, `cued stimulus ${cue}`);
  // During the cue (2 s) nothing flickers: the frames drawn from the moment the cue was seen
  // (frames logged before it may predate the cue message on a loaded machine).
  const from = await page.evaluate(() => window.__reachFrameLog.flicker.length);
  await sleep(300);
  const cueFrames = await page.evaluate((i) => ({ flicker: window.__reachFrameLog.flicker.slice(i), cue: window.__reachStimulus.cue }), from);
  assert.equal(cueFrames.cue, cue, "still the cue");
  assert.ok(cueFrames.flicker.length >= 5, `${cueFrames.flicker.length} frames in 300 ms`);
  assert.ok(cueFrames.flicker.every((f) => f === false), `a stimulus flickered during the cue: ${cueFrames.flicker}`);
  await shot(page, "stimulus-calibration-cue");
  await page.waitForFunction(() => window.__reachStimulus.phase === "flicker", null, { timeout: 10000, polling: 50 });
  await sleep(1000);
  const f = await page.evaluate(() => ({ on: window.__reachFrameLog.flicker.slice(-30).filter(Boolean).length, cue: window.__reachStimulus.cue }));
  assert.equal(f.on, 30, "all stimuli flicker after the cue");
  assert.equal(f.cue, null, "no cue square during the flicker");
  await shot(page, "stimulus-calibration-flicker");
  await sleep(1200); // past a frame-report period
  assert.deepEqual(await page.evaluate(() => window.__reachStimulus.errors), [], "the calibration channel refused a message");
  await page.close();
});

test("pointer as gaze: looking at 'right' moves the cursor right", { timeout: 60000 }, async () => {
  // A model first (fast calibration), then a real-time session whose EEG follows the pointer.
  const cal = await server.api("POST", "/api/v1/subjects/2/calibrations", server.admin, { source: { kind: "virtual", subject_seed: 1 }, pace: "fast" });
  assert.equal(cal.status, 202, cal.text);
  for (let i = 0; i < 120; i++) {
    const c = await server.api("GET", `/api/v1/calibrations/${cal.json.id}`, server.admin);
    if (c.json.status !== "running") {
      assert.equal(c.json.status, "done", JSON.stringify(c.json.error));
      break;
    }
    await sleep(500);
  }
  const ses = await server.api("POST", "/api/v1/sessions", server.admin, {
    subject_id: 2, method: "dv", task: "single", n_trials: 1, targets: [[1000, 310]],
    source: { kind: "gaze", subject_seed: 1 }, pace: "realtime", autostart: true,
  });
  assert.equal(ses.status, 201, ses.text);
  const page = watch(await browser.newPage({ viewport: { width: 1600, height: 900 } }), "stimulus-gaze", problems);
  await page.goto(`${server.url}/stimulus?session=${ses.json.id}`);
  await signIn(page, server.admin);
  await page.waitForFunction(() => window.__reachStimulus?.source === "gaze" && window.__reachStimulus?.cursor, null, { timeout: 15000 });
  // The right pair is beside the workspace, the high-brightness one (index 2) on top: find its
  // centre on screen from the layout (logical 1920 x 1080 scaled into the viewport).
  const box = await page.evaluate(() => {
    const s = Math.min(innerWidth / 1920, innerHeight / 1080);
    const ox = (innerWidth - 1920 * s) / 2, oy = (innerHeight - 1080 * s) / 2;
    const wsRight = (1920 + 1060) / 2;
    const x = wsRight + (1920 - wsRight - 210) / 2 + 105;
    const y = 540 - 5 - 105;
    return { x: ox + x * s, y: oy + y * s };
  });
  await page.mouse.move(box.x, box.y);
  await page.waitForFunction(() => window.__reachStimulus.gaze === 2, null, { timeout: 5000 });
  const x0 = (await page.evaluate(() => window.__reachStimulus.cursor))[0];
  await sleep(6000);
  const x1 = (await page.evaluate(() => window.__reachStimulus.cursor))[0];
  console.log(`# gaze on 'right': cursor x ${x0.toFixed(1)} -> ${x1.toFixed(1)} px in 6 s`);
  assert.ok(x1 - x0 > 40, `cursor x ${x0.toFixed(1)} -> ${x1.toFixed(1)}`);
  await shot(page, "stimulus-gaze");
  // A DV session shows the four bright stimuli only (paper II-E): the dim squares stay black in
  // every frame, and the pointer where the dim "right" one would be is no gaze.
  const lum = await page.evaluate(() => window.__reachFrameLog.lum.slice(-120));
  assert.ok(lum.length > 30, `${lum.length} frames logged`);
  for (const l of lum) assert.equal(l[1] + l[3] + l[5] + l[7], 0, `a dim stimulus was drawn: ${l}`);
  assert.ok(lum.some((l) => l[2] > 0) && lum.some((l) => l[0] > 0), "the bright stimuli are drawn");
  const dimBox = await page.evaluate(() => {
    const s = Math.min(innerWidth / 1920, innerHeight / 1080);
    const ox = (innerWidth - 1920 * s) / 2, oy = (innerHeight - 1080 * s) / 2;
    const wsRight = (1920 + 1060) / 2;
    return { x: ox + (wsRight + (1920 - wsRight - 210) / 2 + 105) * s, y: oy + (540 + 5 + 105) * s };
  });
  await page.mouse.move(dimBox.x, dimBox.y);
  await page.waitForFunction(() => window.__reachStimulus.gaze === null, null, { timeout: 5000 });
  // Gaze and frame messages were all accepted.
  assert.deepEqual(await page.evaluate(() => window.__reachStimulus.errors), []);
  await page.close();
});

test("no console errors on the stimulus pages", () => {
  assert.deepEqual(problems, [], problems.join("\n"));
});
