// The stimulation screen. One 2-D canvas redrawn on every requestAnimationFrame:
// the 8 flickering squares, the workspace with its white edges, the red target and the white
// cursor. Nothing in the frame callback waits for the network: messages only update state
// that the next frame reads.
//   /stimulus                   free run: flicker only (display check)
//   /stimulus?session=ID        a session: cursor and target from `state`, flicker while running
//   /stimulus?calibration=ID    a calibration: red cue square, then flicker, with progress
import { login } from "./auth";
import { h } from "./dom";
import { IntervalStats, RefreshMeter, luminance, refreshWarning } from "./flicker";
import { type Rect, fit, hit, stimulusRects, workspaceRect, SCREEN_W } from "./layout";
import { LiveSocket } from "./live";
import {
  DEFAULT_STIMULI, WORKSPACE_H, WORKSPACE_W, type CalibrationMsg, type HelloMsg, type ServerMessage,
  type SessionState, type StateMsg, type StimulusInfo, type Vec2,
} from "./proto";

// What the tests read: one entry per displayed frame (rAF timestamp, frame index, luminance of
// each stimulus as drawn), plus the current estimates.
export interface FrameLog {
  refreshHz: number;
  frames: number;
  dropped: number;
  t: number[]; // rAF timestamp, ms
  n: number[]; // display frame index since the page started (dropped frames included)
  flicker: boolean[];
  lum: number[][]; // [frame][stimulus index] grey level 0..255
}
declare global {
  interface Window {
    __reachFrameLog?: FrameLog;
    __reachStimulus?: { cursor: Vec2 | null; target: Vec2 | null; mode: string; gaze: number | null; received: number; errors: string[]; cue: number | null; phase: string | null; source: string | null };
  }
}

const LOG_CAP = 6000; // frames kept (~100 s at 60 Hz)
const WARMUP_FRAMES = 30; // intervals measured before the first flicker frame

interface TimedState {
  at: number; // performance.now() on arrival, ms
  cursor: Vec2;
  target: Vec2 | null;
}

export async function stimulusPage(root: HTMLElement): Promise<void> {
  document.body.classList.add("stimulus-body");
  const params = new URLSearchParams(location.search);
  const sessionId = Number(params.get("session") ?? "") || null;
  const calibrationId = Number(params.get("calibration") ?? "") || null;
  const mode = sessionId ? "session" : calibrationId ? "calibration" : "free";

  let token: string | null = null;
  if (mode !== "free") {
    const box = h("div.stimulus-login", {});
    root.append(box);
    token = (await login(box, "Stimulus screen")).token;
    box.remove();
  }

  const canvas = h("canvas.stimulus-canvas", { "data-testid": "stimulus-canvas" });
  const hud = h("div.hud", { "data-testid": "stimulus-hud" });
  const warning = h("div.refresh-warning", { "data-testid": "refresh-warning", hidden: true });
  const banner = h("div.stimulus-banner", { hidden: true });
  const fullBtn = h("button.hud-btn", { onclick: () => void document.documentElement.requestFullscreen?.().catch(() => undefined) }, "Full screen");
  root.append(canvas, warning, banner, h("div.hud-wrap", {}, hud, fullBtn));
  const ctx = canvas.getContext("2d", { alpha: false });
  if (!ctx) throw new Error("no 2-D canvas");

  let stimuli: StimulusInfo[] = DEFAULT_STIMULI;
  let ws: Rect = workspaceRect(WORKSPACE_W, WORKSPACE_H);
  let rects = stimulusRects(stimuli, ws);
  let cursorR = 15;
  let targetR = 25;
  let hello: HelloMsg | null = null;
  let sessionState: SessionState | null = null;
  let calib: CalibrationMsg | null = null;
  let link = mode === "free" ? "free run" : "connecting";
  let prev: TimedState | null = null;
  let last: TimedState | null = null;
  let stateInterval = 33; // ms between state messages, smoothed
  let trialText = "";
  let gaze: number | null = null;

  const log: FrameLog = { refreshHz: 0, frames: 0, dropped: 0, t: [], n: [], flicker: [], lum: [] };
  window.__reachFrameLog = log;
  const probe = { cursor: null as Vec2 | null, target: null as Vec2 | null, mode, gaze: null as number | null, received: 0, errors: [] as string[], cue: null as number | null, phase: null as string | null, source: null as string | null };
  window.__reachStimulus = probe;

  const onMessage = (m: ServerMessage) => {
    probe.received++;
    switch (m.type) {
      case "hello":
        hello = m;
        stimuli = [...m.stimuli].sort((a, b) => a.index - b.index);
        ws = workspaceRect(m.workspace.width_px, m.workspace.height_px);
        rects = stimulusRects(stimuli, ws);
        cursorR = m.cursor_radius_px ?? cursorR;
        targetR = m.target_radius_px ?? targetR;
        if (m.state) sessionState = m.state;
        probe.source = m.source ?? null;
        break;
      case "session":
        sessionState = m.state;
        break;
      case "state": {
        const now = performance.now();
        sessionState = m.session_state;
        if (last) stateInterval = 0.9 * stateInterval + 0.1 * Math.min(200, Math.max(5, now - last.at));
        prev = last;
        last = { at: now, cursor: m.cursor, target: m.target };
        trialText = trialLine(m);
        break;
      }
      case "error":
        probe.errors.push(`${m.code}: ${m.message}`);
        break;
      case "calibration":
        calib = m;
        probe.phase = m.phase;
        break;
      default:
        break;
    }
  };

  let socket: LiveSocket | null = null;
  if (token) {
    const path = sessionId ? `/ws/sessions/${sessionId}` : `/ws/calibrations/${calibrationId}`;
    socket = new LiveSocket(path, token, {
      onMessage,
      onStatus: (s, detail) => {
        link = s === "open" ? "connected" : `${s}${detail ? ` (${detail})` : ""}`;
        banner.hidden = s === "open";
        banner.textContent = s === "reconnecting" ? "Reconnecting to the server…" : s === "closed" ? `Connection closed ${detail}` : "Connecting…";
      },
    });
  }

  // ---- pointer as gaze (sessions whose source is "gaze") ----
  let view = fit(1, 1);
  const toLogical = (ev: PointerEvent): [number, number] => {
    const r = canvas.getBoundingClientRect();
    return [(ev.clientX - r.left - view.ox) / view.scale, (ev.clientY - r.top - view.oy) / view.scale];
  };
  const setGaze = (g: number | null) => {
    if (g === gaze) return;
    gaze = g;
    probe.gaze = g;
    if (hello?.source === "gaze" && hello.role !== "supervisor") socket?.send({ type: "gaze", stimulus: g });
  };
  canvas.addEventListener("pointermove", (ev) => {
    const [x, y] = toLogical(ev);
    const i = rects.findIndex((r) => hit(r, x, y));
    setGaze(i >= 0 ? (stimuli[i]?.index ?? null) : null);
  });
  canvas.addEventListener("pointerleave", () => setGaze(null));
  // Re-send after a reconnect: the server forgets the gaze with the connection.
  window.setInterval(() => {
    if (hello?.source === "gaze" && gaze !== null) socket?.send({ type: "gaze", stimulus: gaze });
  }, 2000);

  // ---- frame loop ----
  const meter = new RefreshMeter(120);
  const stats = new IntervalStats();
  let refresh = 0; // Hz, fixed once measured so the phase does not jump
  let n = 0;
  // n = n0 + round((ts - t0) * R): the refresh periods elapsed since the anchor (t0, n0), so a
  // dropped frame advances n by the periods it lost and the phase never drifts from the display.
  let t0 = 0;
  let n0 = 0;
  let flickerStart = 0; // frame index at the onset of the current flicker period
  let wasOn = false;
  let lastTs: number | undefined;
  let framesSinceReport = 0;
  let droppedSinceReport = 0;
  let lastReport = performance.now();
  let lastRecheck = performance.now();

  const resize = () => {
    const dpr = window.devicePixelRatio || 1;
    canvas.width = Math.round(window.innerWidth * dpr);
    canvas.height = Math.round(window.innerHeight * dpr);
    view = fit(window.innerWidth, window.innerHeight);
  };
  window.addEventListener("resize", resize);
  resize();

  const flickerOn = (): boolean => {
    if (refresh <= 0) return false;
    if (mode === "free") return true;
    if (mode === "calibration") return calib?.phase === "flicker";
    return sessionState === "running";
  };

  const frame = (ts: number) => {
    if (lastTs !== undefined) {
      const dt = ts - lastTs;
      meter.push(dt);
      stats.push(dt);
      if (refresh > 0) {
        const next = Math.max(n + 1, n0 + Math.round(((ts - t0) * refresh) / 1000));
        const lost = next - n - 1;
        log.dropped += lost;
        droppedSinceReport += lost;
        n = next;
      } else n += 1;
    }
    lastTs = ts;
    log.frames++;
    framesSinceReport++;
    const reanchor = (hz: number) => {
      refresh = hz;
      t0 = ts;
      n0 = n;
    };
    if (refresh <= 0 && meter.count >= WARMUP_FRAMES) reanchor(meter.hz());
    const now = performance.now();
    if (refresh > 0 && now - lastRecheck > 2000) {
      // A display mode change (or a wrong first estimate): adopt the new rate.
      lastRecheck = now;
      const m = meter.hz();
      if (Math.abs(m - refresh) / refresh > 0.05) reanchor(m);
    }
    log.refreshHz = refresh;

    const on = flickerOn();
    if (on && !wasOn) flickerStart = n; // phase 0 at every flicker onset
    wasOn = on;

    const dpr = window.devicePixelRatio || 1;
    const s = view.scale * dpr;
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.fillStyle = "#000";
    ctx.fillRect(0, 0, canvas.width, canvas.height);
    ctx.setTransform(s, 0, 0, s, view.ox * dpr, view.oy * dpr);

    const lums: number[] = new Array<number>(8).fill(0);
    stimuli.forEach((st, i) => {
      const L = on ? luminance(st.luminance, st.freq_hz, n - flickerStart, refresh) : st.luminance / 2;
      const g = Math.round(L);
      lums[st.index] = g;
      const r = rects[i];
      if (!r) return;
      ctx.fillStyle = `rgb(${g},${g},${g})`;
      ctx.fillRect(r.x, r.y, r.w, r.h);
    });
    log.t.push(ts);
    log.n.push(n);
    log.flicker.push(on);
    log.lum.push(lums);
    if (log.t.length > LOG_CAP) {
      const cut = log.t.length - LOG_CAP;
      log.t.splice(0, cut);
      log.n.splice(0, cut);
      log.flicker.splice(0, cut);
      log.lum.splice(0, cut);
    }

    // Cue: a red square around the cued stimulus (calibration).
    probe.cue = null;
    if (mode === "calibration" && calib && calib.phase === "cue" && calib.stimulus >= 0) {
      probe.cue = calib.stimulus;
      const i = stimuli.findIndex((st) => st.index === calib!.stimulus);
      const r = rects[i];
      if (r) {
        // Inside the 10 px margin the layout leaves at the screen edges.
        ctx.strokeStyle = "#f00";
        ctx.lineWidth = 6;
        ctx.strokeRect(r.x - 5, r.y - 5, r.w + 10, r.h + 10);
      }
    }
    // Gaze marker (demo aid): a thin grey frame, never bright enough to disturb.
    if (hello?.source === "gaze" && gaze !== null) {
      const r = rects[stimuli.findIndex((st) => st.index === gaze)];
      if (r) {
        ctx.strokeStyle = "#555";
        ctx.lineWidth = 2;
        ctx.strokeRect(r.x - 4, r.y - 4, r.w + 8, r.h + 8);
      }
    }

    // Workspace with white edges.
    ctx.strokeStyle = "#fff";
    ctx.lineWidth = 2;
    ctx.strokeRect(ws.x, ws.y, ws.w, ws.h);

    // Target and cursor, interpolated between the last two states (one interval behind).
    const pos = interpolate(prev, last, now, stateInterval);
    probe.cursor = pos;
    probe.target = last?.target ?? null;
    if (last?.target) {
      ctx.fillStyle = "#e00";
      ctx.beginPath();
      ctx.arc(ws.x + last.target[0], ws.y + last.target[1], targetR, 0, 2 * Math.PI);
      ctx.fill();
    }
    if (pos) {
      ctx.fillStyle = "#fff";
      ctx.beginPath();
      ctx.arc(ws.x + pos[0], ws.y + pos[1], cursorR, 0, 2 * Math.PI);
      ctx.fill();
    }

    // Calibration progress, small and dim at the top edge.
    if (mode === "calibration" && calib) {
      ctx.fillStyle = "#333";
      ctx.fillRect(0, 0, SCREEN_W, 6);
      ctx.fillStyle = "#0a0";
      ctx.fillRect(0, 0, SCREEN_W * calib.fraction, 6);
      ctx.fillStyle = "#888";
      ctx.font = "20px sans-serif";
      ctx.fillText(
        calib.status === "running"
          ? `Block ${calib.block + 1}/${calib.n_blocks} · trial ${calib.trial + 1}/${calib.n_trials_per_block} · ${calib.phase}`
          : `Calibration ${calib.status}`,
        20,
        30,
      );
    } else if (trialText) {
      ctx.fillStyle = "#888";
      ctx.font = "20px sans-serif";
      ctx.fillText(trialText, 20, 30);
    }

    // Frame report, about once a second.
    if (now - lastReport >= 1000 && refresh > 0) {
      const iv = stats.take();
      // Session channels store frame reports; the calibration channel takes only pings.
      if (mode === "session")
        socket?.send({ type: "frames", refresh_hz: refresh, frames: framesSinceReport, dropped: droppedSinceReport, intervals_ms: iv });
      framesSinceReport = 0;
      droppedSinceReport = 0;
      lastReport = now;
      const maxF = Math.max(...stimuli.map((st) => st.freq_hz));
      const w = refreshWarning(refresh, maxF);
      warning.hidden = w === null;
      if (w) warning.textContent = `⚠ ${w}`;
      hud.textContent = `${mode} · ${link} · ${refresh.toFixed(2)} Hz · dropped ${log.dropped} · frame ${n}` + (sessionState ? ` · ${sessionState}` : "");
    }
    requestAnimationFrame(frame);
  };
  hud.textContent = `${mode} · ${link} · measuring refresh rate…`;
  requestAnimationFrame(frame);
}

function trialLine(m: StateMsg): string {
  if (m.trial_index < 0) return m.session_state;
  return `Trial ${m.trial_index + 1}/${m.n_trials}${m.attempt ? ` (attempt ${m.attempt + 1})` : ""} · ${m.phase} · ${m.trial_t.toFixed(1)} s`;
}

// Linear interpolation from the previous to the last state over one state interval.
function interpolate(prev: TimedState | null, last: TimedState | null, now: number, intervalMs: number): Vec2 | null {
  if (!last) return null;
  if (!prev) return last.cursor;
  const a = Math.min(1, Math.max(0, (now - last.at) / intervalMs));
  return [prev.cursor[0] + (last.cursor[0] - prev.cursor[0]) * a, prev.cursor[1] + (last.cursor[1] - prev.cursor[1]) * a];
}
