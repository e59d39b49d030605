// The calibration tab: start one (virtual subject, live stream or a stored recording), follow
// its progress live (WebSocket, with REST polling as the truth), the list of calibrations and
// the report of a finished one: numbers, the Fig. 5a feature scatter and the eq. 9 speed curve.
import { scatterChart, lineChart } from "../charts";
import { h, labeled, pct, select } from "../dom";
import { LiveSocket } from "../live";
import type { Calibration, CalibrationMsg, CalibrationReport, CalibrationSource, Pace, Subject } from "../proto";
import { V_HIGH, V_LOW, speedOfD } from "../speed";
import { type ConsoleContext, headRow, recordingSelect, showFor, utc } from "./common";

export async function calibrationTab(body: HTMLElement, s: Subject, ctx: ConsoleContext): Promise<void> {
  const kind = select("kind", [["virtual", "virtual subject"], ["stream", "live EEG stream"], ["recording", "a stored recording"]], "virtual");
  const recording = await recordingSelect(ctx, s);
  const seed = h("input", { type: "number", name: "subject_seed", value: "1", min: "0", step: "1" });
  const pace = select("pace", [["fast", "fast (simulated clock)"], ["realtime", "real time"]], "fast");
  const win = h("input", { type: "number", name: "window_s", value: "1", min: "0.5", max: "4", step: "0.5" });
  const progress = h("div.progress-box", { "data-testid": "calib-live" });
  const reportBox = h("div", { "data-testid": "calib-report-box" });
  const listBox = h("div", {});
  const follower = new Follower(ctx, progress, reportBox, () => void refreshList());
  ctx.onLeave(() => follower.stop());
  const form = h(
    "form.form-row",
    {
      onsubmit: ctx.notice.submit(async () => {
        const source: CalibrationSource =
          kind.value === "virtual" ? { kind: "virtual", subject_seed: Number(seed.value) }
          : kind.value === "recording" ? { kind: "recording", recording_id: Number(recording.value) }
          : { kind: "stream" };
        const acc = await ctx.api.startCalibration(s.id, { source, pace: pace.value as Pace, window_s: Number(win.value) });
        ctx.notice.ok(`Calibration #${acc.id} started.`);
        follower.follow(acc.id);
        void refreshList();
      }),
    },
    labeled("Source", kind),
    showFor(kind, ["virtual"], labeled("Subject seed", seed)),
    showFor(kind, ["recording"], labeled("Recording", recording)),
    labeled("Pace", pace),
    labeled("Window (s)", win),
    h("button", { type: "submit", "data-testid": "start-calibration" }, "Start calibration"),
  );
  body.append(
    h("div.panel", {}, h("h3", {}, "New calibration"), h("p.small.muted", {}, "4 blocks × 8 trials: a 2 s cue (red square) then 7 s of flicker per trial. Show the stimulus screen to the subject."), ctx.canWrite ? form : null, progress),
    reportBox,
    h("div.panel", {}, h("h3", {}, "Calibrations"), listBox),
  );
  const refreshList = () =>
    ctx.notice.run(async () => {
      const cals = await ctx.api.calibrations(s.id);
      listBox.replaceChildren(calibrationTable(cals, (c) => showReport(reportBox, c), (c) => follower.follow(c.id)));
      const lastDone = [...cals].reverse().find((c) => c.status === "done");
      if (lastDone && !reportBox.firstChild) showReport(reportBox, lastDone);
    });
  await refreshList();
}

function calibrationTable(cals: Calibration[], report: (c: Calibration) => void, follow: (c: Calibration) => void): HTMLElement {
  return h(
    "table.data",
    { "data-testid": "calib-list" },
    headRow(["#", "status", "source", "pace", "progress", "CCA acc", "brightness acc", "model", "created", ""]),
    h(
      "tbody",
      {},
      ...[...cals].reverse().map((c) =>
        h(
          "tr",
          {},
          h("td", {}, String(c.id)),
          h(`td.status-${c.status}`, {}, c.status + (c.error ? ` (${c.error.code})` : "")),
          h("td", {}, c.request.source.kind),
          h("td", {}, c.request.pace),
          h("td", {}, pct(c.progress.fraction)),
          h("td", {}, pct(c.report?.cca_accuracy)),
          h("td", {}, pct(c.report?.brightness_accuracy)),
          h("td", {}, c.model_id ? `#${c.model_id}` : "–"),
          h("td", {}, utc(c.created_utc)),
          h(
            "td",
            {},
            c.status === "done" ? h("button.link", { onclick: () => report(c) }, "report") : null,
            c.status === "running" ? h("button.link", { onclick: () => follow(c) }, "follow") : null,
          ),
        ),
      ),
    ),
  );
}

type Progress = Pick<CalibrationMsg, "phase" | "block" | "trial" | "n_blocks" | "n_trials_per_block" | "fraction" | "stimulus">;

// Follows one running calibration at a time: progress bar and phase, then its report.
class Follower {
  private socket: LiveSocket | null = null;
  private poll: number | undefined;

  constructor(
    private readonly ctx: ConsoleContext,
    private readonly progress: HTMLElement,
    private readonly reportBox: HTMLElement,
    private readonly onEnd: () => void,
  ) {}

  stop(): void {
    this.socket?.close();
    this.socket = null;
    window.clearInterval(this.poll);
  }

  follow(id: number): void {
    this.stop();
    const { api, token } = this.ctx;
    const bar = h("progress", { max: 1, value: 0, "data-testid": "calib-progress" });
    const text = h("span.small", { "data-testid": "calib-phase" }, "connecting…");
    this.progress.replaceChildren(
      h("div.progress-line", {}, h("strong", {}, `Calibration #${id}`), bar, text),
      h("button.secondary", { onclick: () => window.open(`/stimulus?calibration=${id}`, `stimulus-cal-${id}`) }, "Open stimulus screen"),
    );
    let ended = false;
    const finish = async () => {
      if (ended) return;
      ended = true;
      this.stop();
      await this.ctx.notice.run(async () => {
        const c = await api.calibration(id);
        bar.value = c.progress.fraction;
        text.textContent = c.status === "done" ? `done · model #${c.model_id}` : `${c.status}${c.error ? `: ${c.error.code} ${c.error.message}` : ""}`;
        this.progress.dataset.status = c.status;
        if (c.status === "done") showReport(this.reportBox, c);
      });
      this.onEnd();
    };
    const show = (m: Progress) => {
      bar.value = m.fraction;
      text.textContent = `block ${m.block + 1}/${m.n_blocks} · trial ${m.trial + 1}/${m.n_trials_per_block} · ${m.phase}${m.stimulus >= 0 ? ` · cue stimulus ${m.stimulus}` : ""} · ${pct(m.fraction)}`;
    };
    const socket = new LiveSocket(`/ws/calibrations/${id}`, token, {
      onMessage: (m) => {
        if (m.type === "hello" && m.status && m.status !== "running") void finish();
        if (m.type === "calibration") {
          show(m);
          if (m.status !== "running") void finish();
        }
      },
    });
    this.socket = socket;
    // The socket can miss the end (a drop right then): the REST state is the truth.
    this.poll = window.setInterval(async () => {
      try {
        const c = await api.calibration(id);
        if (c.status !== "running") void finish();
        else if (!socket.isOpen) show({ ...c.progress, stimulus: c.progress.stimulus ?? -1 });
      } catch {
        /* keep trying */
      }
    }, 2000);
  }
}

function showReport(box: HTMLElement, c: Calibration): void {
  if (c.report) box.replaceChildren(reportPanel(c, c.report));
}

// The calibration report: numbers, the Fig. 5a feature scatter and the eq. 9 speed curve.
function reportPanel(c: Calibration, r: CalibrationReport): HTMLElement {
  const sigma = r.sigma;
  const hi = r.features?.high ?? [];
  const lo = r.features?.low ?? [];
  // α spans decades (a few windows carry most of the power): log axis when all are positive.
  const logY = [...hi, ...lo].every((p) => p[1] > 0);
  const scatter = scatterChart({ title: "Features by brightness (Fig. 5a)", xLabel: "ρ (canonical correlation)", yLabel: logY ? "α (PSD, log scale)" : "α (PSD)", logY, height: 230 }, [
    { label: `high (${hi.length})`, color: "#d0502f", points: hi },
    { label: `low (${lo.length})`, color: "#2f6fd0", points: lo },
  ]);
  const ds = Array.from({ length: 201 }, (_, i) => -1 + i / 100);
  const curve = lineChart(
    {
      title: "Speed function (eq. 9)",
      xLabel: "d = P(high) − P(low)",
      yLabel: "speed (px/s)",
      height: 230,
      x: [-1, 1],
      y: [V_LOW - 2, V_HIGH + 2],
      vLines: [{ at: sigma, color: "#999", label: "σ" }, { at: r.d_m, color: "#2fa04f", label: "d_m" }],
      hLines: [{ at: r.v_cons_px_s, color: "#2fa04f", label: "v_cons" }],
    },
    [{ label: `σ = ${sigma.toFixed(2)}`, color: "#2f6fd0" }],
  );
  curve.setData([ds, ds.map((d) => speedOfD(d, sigma))]);
  const perBlock = (r.cca_accuracy_per_block ?? []).map((b) => `block ${b.block + 1}: ${pct(b.acc ?? b.accuracy)}`).join(" · ");
  const kv = (k: string, v: string, id?: string) => [h("dt", {}, k), h("dd", id ? { "data-testid": id } : {}, v)];
  return h(
    "div.panel",
    { "data-testid": "calib-report" },
    h("h3", {}, `Calibration #${c.id} report · model #${c.model_id ?? "–"}`),
    h(
      "dl.kv",
      {},
      ...kv("CCA accuracy (4 classes)", pct(r.cca_accuracy), "report-cca"),
      ...kv("Brightness accuracy", pct(r.brightness_accuracy), "report-brightness"),
      ...kv("K (GMM components)", String(r.n_components), "report-k"),
      ...kv("σ (threshold)", r.sigma.toFixed(2), "report-sigma"),
      ...kv("d_m", r.d_m.toFixed(3)),
      ...kv("v_cons", `${r.v_cons_px_s.toFixed(2)} px/s`, "report-vcons"),
      ...kv("windows", `${r.n_windows ?? "–"} (${r.n_feature_windows ?? "–"} with features)`),
      ...kv("per block", perBlock || "–"),
    ),
    h("div.plots", {}, scatter.el, curve.el),
  );
}
