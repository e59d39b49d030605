// The live panels of one session: workspace with the cursor trail (one dot
// per step, Fig. 7), speed and velocity over the trial (Fig. 8), the current class, d and
// alerts, the 3-D arm, and the trials so far. The console shows it with controls; the
// supervisor view without (read-only: it never sends anything but ping).
import type { Api } from "./api";
import { errorText } from "./api";
import { ArmView } from "./arm3d";
import { fmt, h } from "./dom";
import { LiveSocket, type LinkStatus } from "./live";
import { type Chart, lineChart } from "./charts";
import {
  DEFAULT_BOARD, TERMINAL_STATES, WORKSPACE_H, WORKSPACE_W, type AlertMsg, type HelloMsg, type ServerMessage,
  type Session, type SessionAction, type SessionState, type StateMsg, type StepMsg, type TrialMsg, type Vec2,
} from "./proto";
import { V_HIGH, V_LOW } from "./speed";

const DIRS = ["up ↑", "right →", "down ↓", "left ←"];
const WS_SCALE = 0.5; // workspace canvas: 530 x 310 css px for the 1060 x 620 px workspace

export interface LiveViewOptions {
  controls: boolean;
  onState?: (s: SessionState) => void; // the session's state changed (lists refresh on it)
}

declare global {
  interface Window {
    __reachLive?: { states: number; steps: number; arms: number; cursor: Vec2 | null; phase: StateMsg["phase"] | null; q: number[] | null; state: SessionState | null; link: LinkStatus; reconnects: number; errors: string[]; kick: () => void };
  }
}

export class LiveView {
  readonly el: HTMLElement;
  private socket: LiveSocket;
  private arm: ArmView;
  private hello: HelloMsg | null = null;
  private state: StateMsg | null = null;
  private sessionState: SessionState | null = null;
  private trail: Vec2[] = [];
  private steps: StepMsg[] = [];
  private alerts: AlertMsg[] = [];
  private trialRows: TrialMsg[] = [];
  private wsCanvas: HTMLCanvasElement;
  private speedPlot: Chart;
  private velPlot: Chart;
  private statusBox: HTMLElement;
  private stateBadge: HTMLElement;
  private linkBadge: HTMLElement;
  private cursorText: HTMLElement;
  private armText: HTMLElement;
  private alertsBox: HTMLElement;
  private trialsBody: HTMLElement;
  private controlsBox: HTMLElement | null = null;
  private msg: HTMLElement;
  private dirty = { ws: true, plots: true, text: true };
  private raf = 0;
  private probe: NonNullable<Window["__reachLive"]>;

  constructor(
    private readonly api: Api,
    token: string,
    private readonly sessionId: number,
    private readonly opts: LiveViewOptions,
  ) {
    this.wsCanvas = h("canvas.ws-canvas", { "data-testid": "ws-canvas" });
    const dpr = window.devicePixelRatio || 1;
    this.wsCanvas.width = WORKSPACE_W * WS_SCALE * dpr;
    this.wsCanvas.height = WORKSPACE_H * WS_SCALE * dpr;
    this.wsCanvas.style.width = `${WORKSPACE_W * WS_SCALE}px`;
    this.wsCanvas.style.height = `${WORKSPACE_H * WS_SCALE}px`;
    this.speedPlot = lineChart(
      { title: "Speed", xLabel: "trial time (s)", yLabel: "px/s", width: 530, height: 170, y: [0, 40], hLines: [{ at: V_LOW, color: "#999", label: "v_l" }, { at: V_HIGH, color: "#999", label: "v_h" }] },
      [{ label: "speed", color: "#2f6fd0" }],
    );
    this.velPlot = lineChart({ title: "Velocity components", xLabel: "trial time (s)", yLabel: "px/s", width: 530, height: 170 }, [
      { label: "vx", color: "#d0502f" },
      { label: "vy", color: "#2fa04f" },
    ]);
    this.statusBox = h("div.status-grid", { "data-testid": "live-status" });
    this.stateBadge = h("span.badge", { "data-testid": "session-state" }, "…");
    this.linkBadge = h("span.badge.link", { "data-testid": "link-status" }, "connecting");
    this.cursorText = h("span.mono", { "data-testid": "cursor-pos" }, "–");
    this.armText = h("div.mono.small", { "data-testid": "arm-status" }, "–");
    this.alertsBox = h("ul.alerts", { "data-testid": "alerts" });
    this.trialsBody = h("tbody", {});
    this.msg = h("p.error", {});
    this.arm = new ArmView();
    this.arm.setBoard(DEFAULT_BOARD);

    if (opts.controls) {
      this.controlsBox = h("div.controls", { "data-testid": "session-controls" });
    }
    this.el = h(
      "section.live",
      { "data-testid": "live-view", "data-session": String(sessionId) },
      h("div.live-head", {}, h("h2", {}, `Session #${sessionId}`), this.stateBadge, this.linkBadge, h("span.muted", { "data-testid": "session-info" }, "")),
      this.controlsBox,
      this.msg,
      h(
        "div.live-grid",
        {},
        h("div.panel", {}, h("h3", {}, "Workspace"), this.wsCanvas, h("div.small", {}, "cursor ", this.cursorText)),
        h("div.panel.arm-panel", {}, h("h3", {}, "Robot arm (UR5)"), this.arm.el, this.armText),
        h("div.panel.plot-stack", {}, this.speedPlot.el, this.velPlot.el),
        h("div.panel", {}, h("h3", {}, "Decoder"), this.statusBox, h("h3", {}, "Alerts"), this.alertsBox),
      ),
      h(
        "div.panel",
        {},
        h("h3", {}, "Trials"),
        h("table.data", { "data-testid": "live-trials" }, h("thead", {}, h("tr", {}, ...["trial", "attempt", "status", "reaching time (s)", "final dist (px)", "last-4 dist (px)", "decel ok", "tracking err (mm)"].map((t) => h("th", {}, t)))), this.trialsBody),
      ),
    );

    this.probe = { states: 0, steps: 0, arms: 0, cursor: null, phase: null, q: null, state: null, link: "connecting", reconnects: 0, errors: [], kick: () => this.socket.kick() };
    window.__reachLive = this.probe;
    this.socket = new LiveSocket(`/ws/sessions/${sessionId}`, token, {
      onMessage: (m) => this.onMessage(m),
      onStatus: (s, detail) => {
        if (s === "reconnecting" && this.probe.link !== "reconnecting") this.probe.reconnects++;
        this.probe.link = s;
        this.linkBadge.textContent = s === "open" ? "live" : s === "reconnecting" ? `reconnecting… ${detail}` : `${s} ${detail}`;
        this.linkBadge.className = `badge link ${s}`;
      },
    });
    void this.loadSession();
    const loop = () => {
      this.raf = requestAnimationFrame(loop);
      this.render();
    };
    this.raf = requestAnimationFrame(loop);
    this.renderControls();
  }

  private async loadSession(): Promise<void> {
    try {
      const s = await this.api.session(this.sessionId);
      this.applySession(s);
      const trials = await this.api.trials({ session_id: this.sessionId });
      for (const t of trials)
        if (t.status !== "running")
          this.trialRows.push({ type: "trial", event: "ended", trial_id: t.id, trial_index: t.index, attempt: t.attempt, targets: t.targets, status: t.status, metrics: t.metrics });
      this.renderTrials();
      // Joining mid-trial (a supervisor, a reload): the steps so far, from the store.
      const running = trials.find((t) => t.status === "running");
      if (running) {
        const detail = await this.api.trial(running.id);
        const seen = new Set(this.steps.filter((s) => s.trial_id === running.id).map((s) => s.k));
        const earlier = detail.steps
          .filter((s) => !seen.has(s.k))
          .map((s): StepMsg => ({ ...s, type: "step", trial_id: running.id, trial_index: running.index, attempt: running.attempt }));
        if (earlier.length && (this.steps.length === 0 || this.steps[0]!.trial_id === running.id)) {
          this.steps = [...earlier, ...this.steps].sort((a, b) => a.k - b.k);
          this.trail = this.steps.map((s) => s.cursor);
          this.arm.clearTrail();
          for (const s of this.steps) this.arm.addTrail(s.projected);
          this.dirty.plots = this.dirty.ws = this.dirty.text = true;
        }
      }
    } catch (e) {
      this.msg.textContent = errorText(e);
    }
  }

  private applySession(s: Session): void {
    const info = this.el.querySelector("[data-testid=session-info]");
    if (info) info.textContent = `subject ${s.subject_id} · model ${s.model_id} · ${s.config.method} · ${s.config.task} · ${s.config.source.kind} · ${s.config.pace} · ${s.config.n_trials} trials`;
    this.setSessionState(s.state);
  }

  private setSessionState(st: SessionState): void {
    if (st === this.sessionState) return;
    this.sessionState = st;
    this.probe.state = st;
    this.stateBadge.textContent = st;
    this.stateBadge.className = `badge state-${st}`;
    this.renderControls();
    this.opts.onState?.(st);
  }

  private renderControls(): void {
    const box = this.controlsBox;
    if (!box) return;
    box.replaceChildren();
    const st = this.sessionState;
    const act = (a: SessionAction, label: string, enabled: boolean) =>
      h("button", { disabled: !enabled, "data-action": a, onclick: () => void this.control(a) }, label);
    box.append(
      act("start", "Start", st === "created"),
      act("pause", "Pause", st === "running"),
      act("resume", "Resume", st === "paused"),
      act("stop", "Stop", st === "created" || st === "running" || st === "paused"),
      h("button.secondary", { onclick: () => window.open(`/stimulus?session=${this.sessionId}`, `stimulus-${this.sessionId}`) }, "Open stimulus screen"),
    );
  }

  private async control(a: SessionAction): Promise<void> {
    this.msg.textContent = "";
    try {
      const s = await this.api.control(this.sessionId, a);
      this.setSessionState(s.state);
    } catch (e) {
      this.msg.textContent = errorText(e);
    }
  }

  private onMessage(m: ServerMessage): void {
    switch (m.type) {
      case "hello":
        this.hello = m;
        this.arm.setBoard(m.board);
        if (m.state) this.setSessionState(m.state);
        break;
      case "session":
        this.setSessionState(m.state);
        if (TERMINAL_STATES.includes(m.state)) this.pushAlert({ type: "alert", kind: "session.ended", level: "info", message: `session ${m.state}: ${m.reason}`, t: this.state?.t ?? 0 });
        break;
      case "state":
        this.state = m;
        this.probe.states++;
        this.probe.cursor = m.cursor;
        this.probe.phase = m.phase;
        this.setSessionState(m.session_state);
        this.arm.setCursor(m.cursor, this.hello?.cursor_radius_px ?? 15);
        this.arm.setTarget(m.target, this.hello?.target_radius_px ?? 25);
        this.dirty.ws = true;
        this.dirty.text = true;
        break;
      case "step":
        this.probe.steps++;
        this.steps.push(m);
        this.trail.push(m.cursor);
        this.arm.addTrail(m.projected);
        this.dirty.plots = true;
        this.dirty.ws = true;
        this.dirty.text = true;
        break;
      case "arm":
        this.probe.arms++;
        this.probe.q = m.q;
        this.arm.update(m.q, m.tcp.position_mm);
        this.armText.textContent =
          `q (deg) ${m.q.map((x) => ((x * 180) / Math.PI).toFixed(1)).join(", ")} · tcp (mm) ${m.tcp.position_mm.map((x) => x.toFixed(1)).join(", ")} · ${m.tcp_speed_mm_s.toFixed(1)} mm/s` +
          Object.entries(m.flags).filter(([, v]) => v).map(([k]) => ` · ${k}`).join("");
        break;
      case "trial":
        if (m.event === "started") {
          this.trail = [];
          this.steps = [];
          this.arm.clearTrail();
          this.dirty.plots = true;
        } else {
          this.trialRows.push(m);
          this.renderTrials();
        }
        break;
      case "alert":
        this.pushAlert(m);
        break;
      case "error":
        this.probe.errors.push(`${m.code}: ${m.message}`);
        this.msg.textContent = `${m.code}: ${m.message}`;
        break;
      default:
        break;
    }
  }

  private pushAlert(a: AlertMsg): void {
    this.alerts.unshift(a);
    this.alerts.length = Math.min(this.alerts.length, 30);
    this.alertsBox.replaceChildren(...this.alerts.map((x) => h(`li.${x.level}`, {}, `${x.t.toFixed(1)} s · ${x.kind} · ${x.message}`)));
  }

  private renderTrials(): void {
    const rows = [...this.trialRows].sort((a, b) => a.trial_index - b.trial_index || a.attempt - b.attempt);
    this.trialsBody.replaceChildren(
      ...rows.map((t) => {
        const mt = t.metrics;
        return h(
          "tr",
          {},
          h("td", {}, String(t.trial_index + 1)),
          h("td", {}, String(t.attempt + 1)),
          h(`td.status-${t.status}`, {}, t.status ?? ""),
          h("td", {}, fmt(mt?.reaching_time_s)),
          h("td", {}, fmt(mt?.final_distance_px, 1)),
          h("td", {}, fmt(mt?.last4_distance_px, 1)),
          h("td", {}, mt?.deceleration_success === null || mt === undefined || mt === null ? "–" : mt.deceleration_success ? "yes" : "no"),
          h("td", {}, fmt(mt?.tracking_error_mean_mm, 1)),
        );
      }),
    );
  }

  private render(): void {
    if (this.dirty.ws) {
      this.dirty.ws = false;
      this.drawWorkspace();
    }
    if (this.dirty.plots) {
      this.dirty.plots = false;
      const t = this.steps.map((s) => s.t);
      this.speedPlot.setData([t, this.steps.map((s) => s.speed)]);
      this.velPlot.setData([t, this.steps.map((s) => s.velocity[0]), this.steps.map((s) => s.velocity[1])]);
    }
    if (this.dirty.text) {
      this.dirty.text = false;
      const s = this.state;
      const last = this.steps[this.steps.length - 1];
      if (s) this.cursorText.textContent = `(${s.cursor[0].toFixed(1)}, ${s.cursor[1].toFixed(1)}) px`;
      const row = (k: string, v: string, id?: string) => [h("span.k", {}, k), h("span.v", id ? { "data-testid": id } : {}, v)];
      this.statusBox.replaceChildren(
        ...row("trial", s && s.trial_index >= 0 ? `${s.trial_index + 1}/${s.n_trials}${s.attempt ? ` (attempt ${s.attempt + 1})` : ""}` : "–"),
        ...row("phase", s?.phase ?? "–"),
        ...row("session time", s ? `${s.t.toFixed(1)} s` : "–"),
        ...row("trial time", s ? `${s.trial_t.toFixed(1)} s` : "–"),
        ...row("class", last ? (last.class >= 0 ? DIRS[last.class] ?? "?" : "skipped") : "–", "live-class"),
        ...row("d", last ? last.d.toFixed(3) : "–", "live-d"),
        ...row("speed", last ? `${last.speed.toFixed(1)} px/s` : "–"),
        ...row("ρ", last ? last.rho.map((r) => r.toFixed(2)).join(" ") : "–"),
        ...row("tracking error", last ? `${last.tracking_error_mm.toFixed(1)} mm` : "–"),
        ...row("steps (trial)", String(this.steps.length), "live-steps"),
      );
    }
  }

  private drawWorkspace(): void {
    const c = this.wsCanvas.getContext("2d");
    if (!c) return;
    const dpr = window.devicePixelRatio || 1;
    c.setTransform(WS_SCALE * dpr, 0, 0, WS_SCALE * dpr, 0, 0);
    c.fillStyle = "#111";
    c.fillRect(0, 0, WORKSPACE_W, WORKSPACE_H);
    c.strokeStyle = "#fff";
    c.lineWidth = 3;
    c.strokeRect(1.5, 1.5, WORKSPACE_W - 3, WORKSPACE_H - 3);
    const s = this.state;
    const tr = this.hello?.target_radius_px ?? 25;
    const cr = this.hello?.cursor_radius_px ?? 15;
    if (s?.target) {
      c.fillStyle = "#e00";
      c.beginPath();
      c.arc(s.target[0], s.target[1], tr, 0, 2 * Math.PI);
      c.fill();
      c.strokeStyle = "rgba(255,80,80,0.6)";
      c.lineWidth = 1.5;
      c.beginPath();
      c.arc(s.target[0], s.target[1], 30, 0, 2 * Math.PI); // the hit radius (30 px)
      c.stroke();
    }
    c.fillStyle = "#5aa0ff";
    for (const p of this.trail) {
      c.beginPath();
      c.arc(p[0], p[1], 4, 0, 2 * Math.PI);
      c.fill();
    }
    if (s) {
      c.fillStyle = "#fff";
      c.beginPath();
      c.arc(s.cursor[0], s.cursor[1], cr, 0, 2 * Math.PI);
      c.fill();
    }
  }

  dispose(): void {
    cancelAnimationFrame(this.raf);
    this.socket.close();
    this.arm.dispose();
    this.speedPlot.destroy();
    this.velPlot.destroy();
    this.el.remove();
    if (window.__reachLive === this.probe) delete window.__reachLive;
  }
}
