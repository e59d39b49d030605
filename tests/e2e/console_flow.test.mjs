// The operator's and the supervisor's path through a real browser: sign in with
// the admin token, create a subject, run a fast calibration on a virtual subject and read its
// report, start a real-time session on a virtual subject, see the cursor move and the 3-D arm
// follow, watch the same session from a second browser context as a supervisor (no controls,
// reconnects by itself), open the stimulus screen on it, stop it, read the results and
// download the CSV; no console error on any page, a screenshot of each.
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { after, before, test } from "node:test";
import { launchBrowser, shot, signIn, sleep, startServer, watch } from "./harness.mjs";

const CSV_HEADER =
  "trial_id,session_id,subject_id,method,task,index,attempt,status,k,t_s,class,rho_0,rho_1,rho_2,rho_3,alpha,d,speed_px_s,vx_px_s,vy_px_s,cursor_x_px,cursor_y_px,target_x_px,target_y_px,tcp_x_mm,tcp_y_mm,tcp_z_mm,projected_x_mm,projected_y_mm,tracking_error_mm,gaze,gaze_changes";

let server;
let browser;
let stimBrowser; // the stimulus screen runs on its own display in practice: its own browser here
const problems = [];
before(async () => {
  server = await startServer();
  browser = await launchBrowser({ webgl: true });
  stimBrowser = await launchBrowser({ webgl: false });
});
after(async () => {
  await browser?.close();
  await stimBrowser?.close();
  await server?.stop();
});

const live = (page) => page.evaluate(() => {
  const L = window.__reachLive;
  return L ? { states: L.states, steps: L.steps, arms: L.arms, cursor: L.cursor, phase: L.phase, q: L.q, state: L.state, link: L.link, reconnects: L.reconnects, errors: L.errors } : null;
});

// Two probes ms apart that both fall inside a trial: the cursor stands still during the rest
// between trials (3 s or more) and after the last one, so a window that touches a rest says
// nothing about whether the cursor moves. Both ends in "moving" and the window shorter than a
// rest means one trial.
async function trialWindow(page, ms, deadlineMs = 30000) {
  const end = Date.now() + deadlineMs;
  while (Date.now() < end) {
    await page.waitForFunction(() => window.__reachLive?.phase === "moving", null, { timeout: Math.max(1, end - Date.now()) });
    const a = await live(page);
    await sleep(ms);
    const b = await live(page);
    if (a.phase === "moving" && b.phase === "moving") return [a, b];
  }
  throw new Error(`no ${ms} ms window inside one trial within ${deadlineMs} ms`);
}

test("console, calibration, live session, supervisor, stimulus screen, results", { timeout: 240000 }, async (t) => {
  const operatorCtx = await browser.newContext({ viewport: { width: 1500, height: 1000 }, acceptDownloads: true });
  const page = watch(await operatorCtx.newPage(), "console", problems);
  let sessionId;

  await t.test("sign in with the admin token; the token stays out of the URL", async () => {
    await page.goto(`${server.url}/`);
    await signIn(page, server.admin);
    await page.waitForSelector("[data-testid=role]");
    assert.match(await page.textContent("[data-testid=role]"), /admin/);
    assert.ok(!page.url().includes(server.admin.split(".")[2]), "token in the URL");
    // A reload keeps the session (sessionStorage), without asking again.
    await page.reload();
    await page.waitForSelector("[data-testid=role]", { timeout: 10000 });
    await shot(page, "console-empty");
  });

  await t.test("create a subject", async () => {
    await page.fill("[data-testid=subject-code]", "E2E01");
    await page.fill("[data-testid=subject-notes]", "browser test subject");
    await page.click("[data-testid=create-subject]");
    await page.waitForSelector("[data-testid=subject-title]:has-text('E2E01')");
    await page.waitForSelector("[data-testid=subject-item][data-code=E2E01]");
  });

  await t.test("fast calibration on a virtual subject: live progress, then the report", async () => {
    await page.selectOption("select[name=pace]", "fast");
    await page.fill("input[name=subject_seed]", "1");
    await page.click("[data-testid=start-calibration]");
    await page.waitForSelector("[data-testid=calib-progress]");
    await page.waitForSelector("[data-testid=calib-report]", { timeout: 120000 });
    const fraction = await page.$eval("[data-testid=calib-progress]", (el) => el.value);
    assert.equal(fraction, 1, "the progress bar ends full");
    const k = Number(await page.textContent("[data-testid=report-k]"));
    assert.ok(k >= 1 && k <= 4, `K = ${k}`);
    const cca = parseFloat(await page.textContent("[data-testid=report-cca]"));
    assert.ok(cca > 50 && cca <= 100, `CCA accuracy ${cca} %`);
    const vcons = parseFloat(await page.textContent("[data-testid=report-vcons]"));
    assert.ok(vcons >= 18 && vcons <= 36, `v_cons ${vcons}`);
    // The report shown is the server's.
    const cals = (await server.api("GET", "/api/v1/subjects/1/calibrations", server.admin)).json.items;
    assert.equal(cals.length, 1);
    assert.equal(cals[0].status, "done");
    assert.equal(k, cals[0].report.n_components);
    await page.locator("[data-testid=calib-report]").scrollIntoViewIfNeeded();
    await shot(page, "console-calibration-report");
  });

  await t.test("models tab lists the new active model", async () => {
    await page.click("[data-tab=models]");
    await page.waitForSelector("[data-testid=model-list] tbody tr");
    assert.match(await page.textContent("[data-testid=model-list]"), /active/);
  });

  await t.test("start a real-time session: the cursor moves and the 3-D arm follows", async () => {
    await page.click("[data-tab=sessions]");
    await page.waitForSelector("[data-testid=create-session]");
    await page.selectOption("select[name=pace]", "realtime");
    await page.selectOption("select[name=source]", "virtual");
    await page.fill("input[name=n_trials]", "3");
    await shot(page, "console-session-form");
    await page.click("[data-testid=create-session]");
    await page.waitForSelector("[data-testid=live-view]");
    sessionId = Number(await page.getAttribute("[data-testid=live-view]", "data-session"));
    assert.ok(sessionId > 0);
    await page.waitForFunction(() => (window.__reachLive?.states ?? 0) > 5 && (window.__reachLive?.arms ?? 0) > 5, null, { timeout: 20000 });
    const [a, b] = await trialWindow(page, 2500);
    assert.equal(b.state, "running");
    assert.ok(b.states > a.states + 30, `state messages ${a.states} -> ${b.states}`);
    const moved = Math.hypot(b.cursor[0] - a.cursor[0], b.cursor[1] - a.cursor[1]);
    assert.ok(moved > 5, `cursor moved ${moved.toFixed(1)} px in 2.5 s`);
    assert.ok(b.steps >= 2, `${b.steps} steps`);
    assert.ok(b.arms > a.arms + 30, `arm messages ${a.arms} -> ${b.arms}`);
    const dq = Math.max(...b.q.map((q, i) => Math.abs(q - a.q[i])));
    assert.ok(dq > 1e-3, `joint angles changed by ${dq} rad`);
    const updates = Number(await page.getAttribute("[data-testid=arm3d]", "data-updates"));
    assert.ok(updates >= b.arms - 1, `3-D arm updated ${updates} times for ${b.arms} messages`);
    assert.ok(await page.$("[data-testid=arm3d] canvas"), "the 3-D view has a WebGL canvas");
    assert.match(await page.textContent("[data-testid=cursor-pos]"), /\(\d+\.\d, \d+\.\d\) px/);
    assert.equal(await page.isEnabled("[data-action=pause]"), true, "Pause is offered while running");
    await page.locator("[data-testid=live-view]").scrollIntoViewIfNeeded();
    await shot(page, "console-live-session");
  });

  await t.test("'Open stimulus screen' opens the subject's screen without asking for the token again", async () => {
    const [popup] = await Promise.all([page.waitForEvent("popup"), page.click("text=Open stimulus screen")]);
    watch(popup, "stimulus-popup", problems);
    await popup.waitForFunction(() => window.__reachStimulus?.received > 0 && window.__reachStimulus?.cursor, null, { timeout: 15000 });
    assert.equal(await popup.$("[data-testid=token-input]"), null, "the popup asked for the token");
    assert.match(popup.url(), new RegExp(`/stimulus\\?session=${sessionId}$`));
    await popup.close();
  });

  const supCtx = await browser.newContext({ viewport: { width: 1500, height: 1000 } });
  const sup = watch(await supCtx.newPage(), "supervisor", problems);

  await t.test("supervisor (own token, another context) sees the same session, read-only", async () => {
    const tok = await server.api("POST", "/api/v1/tokens", server.admin, { role: "supervisor", label: "colleague" });
    assert.equal(tok.status, 201);
    await sup.goto(`${server.url}/supervisor`);
    await signIn(sup, tok.json.token);
    await sup.waitForSelector(`[data-testid=watch-session][data-session="${sessionId}"]`, { timeout: 10000 });
    await sup.click(`[data-testid=watch-session][data-session="${sessionId}"]`);
    await sup.waitForFunction(() => (window.__reachLive?.states ?? 0) > 5, null, { timeout: 15000 });
    assert.equal(Number(await sup.getAttribute("[data-testid=live-view]", "data-session")), sessionId);
    const [a, b] = await trialWindow(sup, 2000);
    assert.equal(b.state, "running");
    assert.ok(Math.hypot(b.cursor[0] - a.cursor[0], b.cursor[1] - a.cursor[1]) > 2, "the supervisor's cursor moves");
    assert.ok(b.arms > a.arms, "the supervisor's arm updates");
    // Same session as the console: the cursors agree to within the motion of one state period.
    const c = await live(page);
    const d = await live(sup);
    assert.ok(Math.hypot(c.cursor[0] - d.cursor[0], c.cursor[1] - d.cursor[1]) < 15, `console ${c.cursor} vs supervisor ${d.cursor}`);
    // Joined mid-trial, it still shows the trial's steps so far (from the store): the same
    // count as the console, give or take the step in flight.
    const nc = Number(await page.textContent("[data-testid=live-steps]"));
    const ns = Number(await sup.textContent("[data-testid=live-steps]"));
    assert.ok(Math.abs(nc - ns) <= 1, `steps in the trial: console ${nc}, supervisor ${ns}`);
    assert.equal(await sup.$("[data-testid=session-controls]"), null, "the supervisor has session controls");
    assert.equal(await sup.$$eval("[data-action]", (els) => els.length), 0, "start/pause/stop buttons on the supervisor view");
    assert.equal(await sup.$("[data-testid=create-session]"), null);
    await shot(sup, "supervisor-live");
  });

  await t.test("the supervisor view reconnects by itself and says so", async () => {
    await sup.evaluate(() => window.__reachLive.kick());
    await sup.waitForSelector("[data-testid=link-status]:has-text('reconnecting')", { timeout: 5000 });
    await shot(sup, "supervisor-reconnecting");
    await sup.waitForFunction(() => window.__reachLive?.link === "open", null, { timeout: 15000 });
    const a = await live(sup);
    await sleep(1000);
    const b = await live(sup);
    assert.ok(b.reconnects >= 1);
    assert.ok(b.states > a.states, "state messages flow again after the reconnect");
  });

  await t.test("the stimulus screen of the session shows cursor and target and flickers", async () => {
    const stim = watch(await stimBrowser.newPage({ viewport: { width: 1600, height: 900 } }), "stimulus-session", problems);
    await stim.goto(`${server.url}/stimulus?session=${sessionId}`);
    await signIn(stim, server.admin); // a fresh tab has its own sessionStorage
    await stim.waitForFunction(() => window.__reachStimulus?.cursor && window.__reachStimulus?.target && (window.__reachFrameLog?.refreshHz ?? 0) > 0, null, { timeout: 15000 });
    await stim.waitForFunction(() => window.__reachFrameLog.flicker.filter(Boolean).length > 60, null, { timeout: 15000 });
    const s = await stim.evaluate(() => ({ c: window.__reachStimulus.cursor, flick: window.__reachFrameLog.flicker.slice(-30).filter(Boolean).length, hz: window.__reachFrameLog.refreshHz, hud: document.querySelector("[data-testid=stimulus-hud]").textContent }));
    assert.equal(s.flick, 30, `the stimuli flicker while the session runs: ${JSON.stringify(s)}`);
    // Its frame reports (about 1/s) were accepted: the server answered none with an error.
    await sleep(1500);
    assert.deepEqual(await stim.evaluate(() => window.__reachStimulus.errors), []);
    console.log(`# stimulus screen beside the live views: ${s.hud}`);
    await shot(stim, "stimulus-session");
    await stim.close();
  });

  await t.test("pause and resume from the console; the supervisor follows", async () => {
    await page.click("[data-action=pause]");
    await page.waitForSelector("[data-testid=session-state]:has-text('paused')", { timeout: 10000 });
    await sup.waitForSelector("[data-testid=session-state]:has-text('paused')", { timeout: 10000 });
    assert.equal(await page.isEnabled("[data-action=resume]"), true);
    await page.click("[data-action=resume]");
    await page.waitForSelector("[data-testid=session-state]:has-text('running')", { timeout: 10000 });
    await sup.waitForSelector("[data-testid=session-state]:has-text('running')", { timeout: 10000 });
  });

  await t.test("stop from the console; the supervisor sees it", async () => {
    await page.click("[data-action=stop]");
    await page.waitForSelector("[data-testid=session-state]:has-text('stopped')", { timeout: 10000 });
    await sup.waitForSelector("[data-testid=session-state]:has-text('stopped')", { timeout: 10000 });
    const s = await server.api("GET", `/api/v1/sessions/${sessionId}`, server.admin);
    assert.equal(s.json.state, "stopped");
    // Neither view had a message of its refused by the server.
    assert.deepEqual((await live(page)).errors, []);
    assert.deepEqual((await live(sup)).errors, []);
  });

  await t.test("results: tables, plots and the CSV of the steps", async () => {
    // A fast session so that there are ended trials to tabulate.
    const fast = await server.api("POST", "/api/v1/sessions", server.admin, { subject_id: 1, method: "dv", task: "single", n_trials: 2, source: { kind: "virtual", subject_seed: 1 }, pace: "fast", autostart: true });
    assert.equal(fast.status, 201, fast.text);
    for (let i = 0; i < 120; i++) {
      const s = await server.api("GET", `/api/v1/sessions/${fast.json.id}`, server.admin);
      if (["finished", "failed", "stopped", "aborted"].includes(s.json.state)) break;
      await sleep(500);
    }
    await page.click("[data-tab=results]");
    await page.waitForSelector("[data-testid=results-single]");
    await page.waitForSelector("[data-testid=trial-list] tbody tr");
    const rows = await page.$$eval("[data-testid=trial-list] tbody tr", (trs) => trs.length);
    const trials = (await server.api("GET", "/api/v1/trials?subject_id=1&limit=500", server.admin)).json.items;
    assert.equal(rows, trials.length);
    const [download] = await Promise.all([page.waitForEvent("download"), page.click("[data-testid=csv-download]")]);
    const csv = readFileSync(await download.path(), "utf8");
    const lines = csv.split(/\r?\n/).filter(Boolean);
    assert.equal(lines[0], CSV_HEADER);
    assert.ok(lines.length > 2, `${lines.length} CSV lines`);
    await shot(page, "console-results");
  });

  await operatorCtx.close();
  await supCtx.close();
});

test("no console errors on any page", () => {
  assert.deepEqual(problems, [], problems.join("\n"));
});
