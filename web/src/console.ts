// The operator console (issue 7 §2): subjects, calibration with live progress and its report,
// models, sessions with the live panels, results and CSV export; tokens for an admin.
import { type Api, errorText } from "./api";
import { login, logout } from "./auth";
import { clear, fmt, h, labeled, pct, select } from "./dom";
import { LiveSocket } from "./live";
import { LiveView } from "./liveview";
import { Plot, barChart } from "./plot";
import {
  METHODS, TASKS, type Calibration, type CalibrationMsg, type CalibrationSource, type CalibrationReport, type Me, type Method,
  type ModelSummary, type Pace, type ResultsAgg, type Role, type Session, type SessionCreateRequest, type Subject, type Task,
} from "./proto";
import { V_HIGH, V_LOW, speedOfD } from "./speed";

type Tab = "calibration" | "models" | "sessions" | "results";
const METHOD_LABEL: Record<Method, string> = { proposed: "Proposed", dav: "DAV", dv: "DV" };

export async function consolePage(root: HTMLElement): Promise<void> {
  const { api, token, me } = await login(root, "SSVEP Reach — operator console");
  new Console(root, api, token, me);
}

class Console {
  private subjects: Subject[] = [];
  private subject: Subject | null = null;
  private tab: Tab = "calibration";
  private list = h("ul.subject-list", { "data-testid": "subject-list" });
  private main = h("main.main", {});
  private flash = h("div.flash", { "data-testid": "flash" });
  private live: LiveView | null = null;
  private calibSocket: LiveSocket | null = null;
  private calibPoll: number | undefined;
  private readonly canWrite: boolean;

  constructor(root: HTMLElement, private readonly api: Api, private readonly token: string, private readonly me: Me) {
    this.canWrite = me.role !== "supervisor";
    const code = h("input", { name: "code", placeholder: "S01", required: true, pattern: "[A-Za-z0-9_.\\-]{1,64}", "data-testid": "subject-code" });
    const notes = h("input", { name: "notes", placeholder: "notes (optional)", "data-testid": "subject-notes" });
    const createForm = h(
      "form.stack",
      {
        onsubmit: async (ev: Event) => {
          ev.preventDefault();
          try {
            const s = await this.api.createSubject({ code: code.value.trim(), ...(notes.value.trim() ? { notes: notes.value.trim() } : {}) });
            code.value = "";
            notes.value = "";
            await this.loadSubjects();
            this.select(s);
            this.note(`Subject ${s.code} created.`);
          } catch (e) {
            this.note(errorText(e), true);
          }
        },
      },
      h("h3", {}, "New subject"),
      code,
      notes,
      h("button", { type: "submit", "data-testid": "create-subject" }, "Create"),
    );
    root.append(
      h(
        "header.top",
        {},
        h("h1", {}, "SSVEP Reach"),
        h("span.muted", {}, "operator console"),
        h("span.spacer", {}),
        h("a", { href: "/stimulus", target: "_blank" }, "Stimulus screen (free run)"),
        h("a", { href: "/supervisor", target: "_blank" }, "Supervisor view"),
        me.role === "admin" ? h("button.secondary", { onclick: () => this.showTokens() }, "Tokens") : null,
        h("span.badge", { "data-testid": "role" }, `${me.label} · ${me.role}`),
        h("button.secondary", { onclick: logout }, "Sign out"),
      ),
      this.flash,
      h("div.layout", {}, h("nav.side", {}, h("h3", {}, "Subjects"), this.list, this.canWrite ? createForm : null), this.main),
    );
    this.main.append(h("p.muted", {}, "Choose or create a subject."));
    void this.loadSubjects();
  }

  private note(text: string, error = false): void {
    this.flash.textContent = text;
    this.flash.className = `flash ${error ? "error" : "ok"}`;
  }

  private async loadSubjects(): Promise<void> {
    try {
      this.subjects = await this.api.subjects();
    } catch (e) {
      this.note(errorText(e), true);
    }
    this.list.replaceChildren(
      ...this.subjects.map((s) =>
        h(
          "li",
          {},
          h("button.link", { class: s.id === this.subject?.id ? "link active" : "link", "data-testid": "subject-item", "data-code": s.code, onclick: () => this.select(s) }, s.code),
        ),
      ),
    );
  }

  private select(s: Subject): void {
    this.subject = s;
    void this.loadSubjects();
    this.render();
  }

  private closeLive(): void {
    this.live?.dispose();
    this.live = null;
    this.calibSocket?.close();
    this.calibSocket = null;
    window.clearInterval(this.calibPoll);
  }

  private render(): void {
    this.closeLive();
    clear(this.main);
    const s = this.subject;
    if (!s) return;
    const tabs: [Tab, string][] = [["calibration", "Calibration"], ["models", "Models"], ["sessions", "Sessions"], ["results", "Results"]];
    this.main.append(
      this.subjectHeader(s),
      h("div.tabs", {}, ...tabs.map(([t, label]) => h("button", { class: t === this.tab ? "tab active" : "tab", "data-tab": t, onclick: () => { this.tab = t; this.render(); } }, label))),
    );
    const body = h("div.tab-body", {});
    this.main.append(body);
    if (this.tab === "calibration") void this.calibrationTab(body, s);
    else if (this.tab === "models") void this.modelsTab(body, s);
    else if (this.tab === "sessions") void this.sessionsTab(body, s);
    else void this.resultsTab(body, s);
  }

  private subjectHeader(s: Subject): HTMLElement {
    const box = h("div.subject-head", {});
    const show = () => {
      box.replaceChildren(
        ...[h("h2", { "data-testid": "subject-title" }, `Subject ${s.code}`),
        h("span.muted", {}, s.notes || "no notes"),
        this.canWrite ? h("button.secondary", { onclick: edit }, "Edit") : null,
        this.canWrite ? h("button.secondary", { onclick: remove }, "Delete") : null,
      ].filter((x): x is HTMLElement => x !== null));
    };
    const remove = async () => {
      if (!window.confirm(`Delete subject ${s.code} with all its recordings, models, sessions and trials?`)) return;
      try {
        await this.api.deleteSubject(s.id);
        this.subject = null;
        this.note(`Subject ${s.code} deleted.`);
        await this.loadSubjects();
        this.render();
        this.main.append(h("p.muted", {}, "Choose or create a subject."));
      } catch (e) {
        this.note(errorText(e), true);
      }
    };
    const edit = () => {
      const code = h("input", { value: s.code, name: "code" });
      const notes = h("input", { value: s.notes, name: "notes", size: 40 });
      box.replaceChildren(
        h(
          "form.inline",
          {
            onsubmit: async (ev: Event) => {
              ev.preventDefault();
              try {
                const u = await this.api.patchSubject(s.id, { code: code.value.trim(), notes: notes.value });
                Object.assign(s, u);
                await this.loadSubjects();
                show();
              } catch (e) {
                this.note(errorText(e), true);
              }
            },
          },
          code,
          notes,
          h("button", { type: "submit" }, "Save"),
          h("button.secondary", { type: "button", onclick: show }, "Cancel"),
        ),
      );
    };
    show();
    return box;
  }

  // ---- calibration ----
  private async calibrationTab(body: HTMLElement, s: Subject): Promise<void> {
    const kind = select("kind", [["virtual", "virtual subject"], ["stream", "live EEG stream"], ["recording", "a stored recording"]], "virtual");
    const recording = await this.recordingSelect(s);
    const seed = h("input", { type: "number", name: "subject_seed", value: "1", min: "0", step: "1" });
    const pace = select("pace", [["fast", "fast (simulated clock)"], ["realtime", "real time"]], "fast");
    const win = h("input", { type: "number", name: "window_s", value: "1", min: "0.5", max: "4", step: "0.5" });
    const progress = h("div.progress-box", { "data-testid": "calib-live" });
    const reportBox = h("div", { "data-testid": "calib-report-box" });
    const listBox = h("div", {});
    const form = h(
      "form.form-row",
      {
        onsubmit: async (ev: Event) => {
          ev.preventDefault();
          try {
            const source: CalibrationSource =
              kind.value === "virtual" ? { kind: "virtual", subject_seed: Number(seed.value) }
              : kind.value === "recording" ? { kind: "recording", recording_id: Number(recording.value) }
              : { kind: "stream" };
            const acc = await this.api.startCalibration(s.id, { source, pace: pace.value as Pace, window_s: Number(win.value) });
            this.note(`Calibration #${acc.id} started.`);
            this.followCalibration(acc.id, progress, reportBox, () => void refreshList());
            void refreshList();
          } catch (e) {
            this.note(errorText(e), true);
          }
        },
      },
      labeled("Source", kind),
      showFor(kind, ["virtual"], labeled("Subject seed", seed)),
      showFor(kind, ["recording"], labeled("Recording", recording)),
      labeled("Pace", pace),
      labeled("Window (s)", win),
      h("button", { type: "submit", "data-testid": "start-calibration" }, "Start calibration"),
    );
    body.append(
      h("div.panel", {}, h("h3", {}, "New calibration"), h("p.small.muted", {}, "4 blocks × 8 trials: a 2 s cue (red square) then 7 s of flicker per trial. Show the stimulus screen to the subject."), this.canWrite ? form : null, progress),
      reportBox,
      h("div.panel", {}, h("h3", {}, "Calibrations"), listBox),
    );
    const refreshList = async () => {
      try {
        const cals = await this.api.calibrations(s.id);
        listBox.replaceChildren(
          h(
            "table.data",
            { "data-testid": "calib-list" },
            h("thead", {}, h("tr", {}, ...["#", "status", "source", "pace", "progress", "CCA acc", "brightness acc", "model", "created", ""].map((t) => h("th", {}, t)))),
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
                  h("td", {}, c.created_utc.replace("T", " ").slice(0, 19)),
                  h(
                    "td",
                    {},
                    c.status === "done" ? h("button.link", { onclick: () => this.showReport(reportBox, c) }, "report") : null,
                    c.status === "running" ? h("button.link", { onclick: () => this.followCalibration(c.id, progress, reportBox, () => void refreshList()) }, "follow") : null,
                  ),
                ),
              ),
            ),
          ),
        );
        const lastDone = [...cals].reverse().find((c) => c.status === "done");
        if (lastDone && !reportBox.firstChild) this.showReport(reportBox, lastDone);
      } catch (e) {
        listBox.textContent = errorText(e);
      }
    };
    await refreshList();
  }

  private followCalibration(id: number, progress: HTMLElement, reportBox: HTMLElement, onEnd: () => void): void {
    this.calibSocket?.close();
    window.clearInterval(this.calibPoll);
    const bar = h("progress", { max: 1, value: 0, "data-testid": "calib-progress" });
    const text = h("span.small", { "data-testid": "calib-phase" }, "connecting…");
    progress.replaceChildren(
      h("div.progress-line", {}, h("strong", {}, `Calibration #${id}`), bar, text),
      h("button.secondary", { onclick: () => window.open(`/stimulus?calibration=${id}`, `stimulus-cal-${id}`) }, "Open stimulus screen"),
    );
    let ended = false;
    const finish = async () => {
      if (ended) return;
      ended = true;
      this.calibSocket?.close();
      window.clearInterval(this.calibPoll);
      try {
        const c = await this.api.calibration(id);
        bar.value = c.progress.fraction;
        text.textContent = c.status === "done" ? `done · model #${c.model_id}` : `${c.status}${c.error ? `: ${c.error.code} ${c.error.message}` : ""}`;
        progress.dataset.status = c.status;
        if (c.status === "done") this.showReport(reportBox, c);
      } catch (e) {
        text.textContent = errorText(e);
      }
      onEnd();
    };
    const show = (m: Pick<CalibrationMsg, "phase" | "block" | "trial" | "n_blocks" | "n_trials_per_block" | "fraction" | "stimulus">) => {
      bar.value = m.fraction;
      text.textContent = `block ${m.block + 1}/${m.n_blocks} · trial ${m.trial + 1}/${m.n_trials_per_block} · ${m.phase}${m.stimulus >= 0 ? ` · cue stimulus ${m.stimulus}` : ""} · ${pct(m.fraction)}`;
    };
    this.calibSocket = new LiveSocket(`/ws/calibrations/${id}`, this.token, {
      onMessage: (m) => {
        if (m.type === "hello" && m.status && m.status !== "running") void finish();
        if (m.type === "calibration") {
          show(m);
          if (m.status !== "running") void finish();
        }
      },
    });
    // The socket can miss the end (a drop right then): the REST state is the truth.
    this.calibPoll = window.setInterval(async () => {
      try {
        const c = await this.api.calibration(id);
        if (c.status !== "running") void finish();
        else if (!this.calibSocket?.isOpen) show({ ...c.progress, stimulus: c.progress.stimulus ?? -1 });
      } catch {
        /* keep trying */
      }
    }, 2000);
  }

  private showReport(box: HTMLElement, c: Calibration): void {
    const r = c.report;
    if (!r) return;
    box.replaceChildren(reportPanel(c, r));
  }

  // The subject's recordings (for the "recording" sources), newest first.
  private async recordingSelect(s: Subject): Promise<HTMLSelectElement> {
    let recs: { id: number; label: string }[] = [];
    try {
      recs = (await this.api.recordings(s.id)).reverse().map((r) => ({ id: r.id, label: `#${r.id} · ${r.origin} · ${r.format} · ${(r.n_samples / r.srate_hz).toFixed(0)} s` }));
    } catch {
      /* listed as none */
    }
    return select("recording_id", recs.length ? recs.map((r): [string, string] => [String(r.id), r.label]) : [["", "none"]]);
  }

  // ---- models ----
  private async modelsTab(body: HTMLElement, s: Subject): Promise<void> {
    try {
      const models = await this.api.models(s.id);
      body.append(
        h(
          "div.panel",
          {},
          h("h3", {}, "Models"),
          models.length === 0 ? h("p.muted", {}, "No model yet: run a calibration.") : null,
          h(
            "table.data",
            { "data-testid": "model-list" },
            h("thead", {}, h("tr", {}, ...["version", "id", "calibration", "created", "active", ""].map((t) => h("th", {}, t)))),
            h(
              "tbody",
              {},
              ...[...models].reverse().map((m) =>
                h(
                  "tr",
                  {},
                  h("td", {}, `v${m.version}`),
                  h("td", {}, `#${m.id}`),
                  h("td", {}, m.calibration_id ? `#${m.calibration_id}` : "–"),
                  h("td", {}, m.created_utc.replace("T", " ").slice(0, 19)),
                  h("td", {}, m.active ? h("span.badge.state-running", {}, "active") : ""),
                  h(
                    "td",
                    {},
                    !m.active && this.canWrite
                      ? h("button.secondary", {
                          onclick: async () => {
                            try {
                              await this.api.activateModel(s.id, m.id);
                              this.note(`Model v${m.version} is now active.`);
                              this.render();
                            } catch (e) {
                              this.note(errorText(e), true);
                            }
                          },
                        }, "Activate")
                      : null,
                  ),
                ),
              ),
            ),
          ),
        ),
      );
    } catch (e) {
      body.append(h("p.error", {}, errorText(e)));
    }
  }

  // ---- sessions ----
  private async sessionsTab(body: HTMLElement, s: Subject): Promise<void> {
    let models: ModelSummary[] = [];
    try {
      models = await this.api.models(s.id);
    } catch (e) {
      this.note(errorText(e), true);
    }
    const model = select("model_id", [["", "active model"], ...[...models].reverse().map((m): [string, string] => [String(m.id), `v${m.version} (#${m.id})${m.active ? " · active" : ""}`])]);
    const method = select("method", METHODS.map((m): [string, string] => [m, METHOD_LABEL[m]]), "proposed");
    const task = select("task", TASKS.map((t): [string, string] => [t, t === "single" ? "single target" : "multi target (3)"]), "single");
    const source = select("source", [["virtual", "virtual subject"], ["gaze", "pointer as gaze"], ["stream", "live EEG stream"], ["recording", "replay a recording"]], "virtual");
    const recording = await this.recordingSelect(s);
    const seed = h("input", { type: "number", name: "subject_seed", value: "1", min: "0" });
    const robot = select("robot", [["sim", "simulated UR5"], ["ur", "real UR5"]], "sim");
    const pace = select("pace", [["realtime", "real time"], ["fast", "fast"]], "realtime");
    const nTrials = h("input", { type: "number", name: "n_trials", min: "1", max: "50", placeholder: "default" });
    const rngSeed = h("input", { type: "number", name: "seed", min: "0", placeholder: "random" });
    const autostart = h("input", { type: "checkbox", name: "autostart", checked: true });
    const liveBox = h("div", {});
    const listBox = h("div", {});
    const open = (id: number) => {
      this.live?.dispose();
      this.live = new LiveView(this.api, this.token, id, { controls: this.canWrite, onState: () => void refresh() });
      liveBox.replaceChildren(this.live.el);
    };
    const refresh = async () => {
      try {
        const sessions = await this.api.sessions({ subject_id: s.id });
        listBox.replaceChildren(sessionTable(sessions, open));
      } catch (e) {
        listBox.textContent = errorText(e);
      }
    };
    const form = h(
      "form.form-grid",
      {
        onsubmit: async (ev: Event) => {
          ev.preventDefault();
          const req: SessionCreateRequest = {
            subject_id: s.id,
            method: method.value as Method,
            task: task.value as Task,
            source:
              source.value === "stream" ? { kind: "stream" }
              : source.value === "recording" ? { kind: "recording", recording_id: Number(recording.value) }
              : { kind: source.value as "virtual" | "gaze", subject_seed: Number(seed.value) },
            robot: robot.value as "sim" | "ur",
            pace: pace.value as Pace,
            autostart: autostart.checked,
          };
          if (model.value) req.model_id = Number(model.value);
          if (nTrials.value) req.n_trials = Number(nTrials.value);
          if (rngSeed.value) req.seed = Number(rngSeed.value);
          try {
            const ss = await this.api.createSession(req);
            this.note(`Session #${ss.id} ${ss.state}.`);
            await refresh();
            open(ss.id);
          } catch (e) {
            this.note(errorText(e), true);
          }
        },
      },
      labeled("Model", model),
      labeled("Method", method),
      labeled("Task", task),
      labeled("Source", source),
      showFor(source, ["virtual", "gaze"], labeled("Subject seed", seed)),
      showFor(source, ["recording"], labeled("Recording", recording)),
      labeled("Robot", robot),
      labeled("Pace", pace),
      labeled("Trials", nTrials),
      labeled("Seed", rngSeed),
      h("label.field.check", {}, autostart, h("span", {}, "start at once")),
      h("button", { type: "submit", "data-testid": "create-session" }, "Create session"),
    );
    if (this.canWrite) body.append(h("div.panel", {}, h("h3", {}, "New session"), form));
    body.append(
      h("div.panel", {}, h("div.row", {}, h("h3", {}, "Sessions"), h("button.secondary", { onclick: () => void refresh() }, "Refresh")), listBox),
      liveBox,
    );
    await refresh();
  }

  // ---- results ----
  private async resultsTab(body: HTMLElement, s: Subject): Promise<void> {
    try {
      const [sum, trials] = await Promise.all([this.api.summary(s.id), this.api.trials({ subject_id: s.id })]);
      const csvBtn = h("button", {
        "data-testid": "csv-download",
        onclick: async () => {
          try {
            const csv = await this.api.trialsCsv({ subject_id: s.id });
            const url = URL.createObjectURL(new Blob([csv], { type: "text/csv" }));
            const a = h("a", { href: url, download: `reach-subject-${s.code}-steps.csv` });
            document.body.append(a);
            a.click();
            a.remove();
            setTimeout(() => URL.revokeObjectURL(url), 5000);
          } catch (e) {
            this.note(errorText(e), true);
          }
        },
      }, "Download steps (CSV)");
      const tables = TASKS.map((task) => resultsTable(task, METHODS.map((m) => [m, sum.methods[m][task]] as const)));
      const get = (task: Task, f: (a: ResultsAgg) => number | null) => METHODS.map((m) => { const a = sum.methods[m][task]; return a ? f(a) : null; });
      const groups = (f: (a: ResultsAgg) => number | null) =>
        TASKS.map((task, i) => ({ label: task, color: i ? "#d0902f" : "#2f6fd0", values: get(task, f) }));
      const cats = METHODS.map((m) => METHOD_LABEL[m]);
      body.append(
        h("div.panel", {}, h("div.row", {}, h("h3", {}, "Results by method (means over ended trials)"), csvBtn), ...tables),
        h(
          "div.panel.plots",
          {},
          barChart("Reaching time (Fig. 10)", "s", cats, groups((a) => a.reaching_time_s)),
          barChart("Final distance (Fig. 10)", "px", cats, groups((a) => a.final_distance_px)),
          // Deceleration is the proposed method's criterion (method.md §9): the others have no bar.
          barChart("Successful deceleration (Fig. 11)", "fraction", cats, groups((a) => a.deceleration_success).map((g) => ({ ...g, values: g.values.map((v, i) => (METHODS[i] === "proposed" ? v : null)) }))),
          barChart("Failures (Fig. 11)", "count", cats, groups((a) => a.failures)),
        ),
        h(
          "div.panel",
          {},
          h("h3", {}, `Trials (${trials.length})`),
          h(
            "table.data",
            { "data-testid": "trial-list" },
            h("thead", {}, h("tr", {}, ...["id", "session", "method", "task", "index", "attempt", "status", "reaching time (s)", "final dist (px)", "last-4 (px)", "decel", "failures", "track err (mm)"].map((t) => h("th", {}, t)))),
            h(
              "tbody",
              {},
              ...trials.map((t) =>
                h(
                  "tr",
                  {},
                  ...[t.id, t.session_id, METHOD_LABEL[t.method], t.task, t.index + 1, t.attempt + 1].map((v) => h("td", {}, String(v))),
                  h(`td.status-${t.status}`, {}, t.status),
                  h("td", {}, fmt(t.metrics?.reaching_time_s)),
                  h("td", {}, fmt(t.metrics?.final_distance_px, 1)),
                  h("td", {}, fmt(t.metrics?.last4_distance_px, 1)),
                  h("td", {}, t.metrics?.deceleration_success === null || !t.metrics ? "–" : t.metrics.deceleration_success ? "yes" : "no"),
                  h("td", {}, t.metrics ? String(t.metrics.failures) : "–"),
                  h("td", {}, fmt(t.metrics?.tracking_error_mean_mm, 1)),
                ),
              ),
            ),
          ),
        ),
      );
    } catch (e) {
      body.append(h("p.error", {}, errorText(e)));
    }
  }

  // ---- tokens (admin) ----
  private async showTokens(): Promise<void> {
    this.closeLive();
    this.subject = null;
    void this.loadSubjects();
    clear(this.main);
    const role = select("role", [["supervisor", "supervisor"], ["operator", "operator"], ["admin", "admin"]], "supervisor");
    const label = h("input", { name: "label", placeholder: "label, e.g. colleague", required: true });
    const shown = h("div", {});
    const listBox = h("div", {});
    const refresh = async () => {
      const tokens = await this.api.tokens();
      listBox.replaceChildren(
        h(
          "table.data",
          {},
          h("thead", {}, h("tr", {}, ...["#", "role", "label", "created", "revoked", ""].map((t) => h("th", {}, t)))),
          h(
            "tbody",
            {},
            ...tokens.map((t) =>
              h(
                "tr",
                {},
                h("td", {}, String(t.id)),
                h("td", {}, t.role),
                h("td", {}, t.label),
                h("td", {}, t.created_utc.slice(0, 19)),
                h("td", {}, t.revoked_utc ? t.revoked_utc.slice(0, 19) : "–"),
                h("td", {}, !t.revoked_utc && t.id !== this.me.token_id ? h("button.secondary", { onclick: async () => { await this.api.revokeToken(t.id); await refresh(); } }, "Revoke") : null),
              ),
            ),
          ),
        ),
      );
    };
    this.main.append(
      h(
        "div.panel",
        {},
        h("h2", {}, "Access tokens"),
        h(
          "form.form-row",
          {
            onsubmit: async (ev: Event) => {
              ev.preventDefault();
              try {
                const t = await this.api.createToken(role.value as Role, label.value.trim());
                shown.replaceChildren(h("p", {}, `New ${t.role} token (shown once, give it to its holder):`), h("code.token", { "data-testid": "new-token" }, t.token));
                await refresh();
              } catch (e) {
                this.note(errorText(e), true);
              }
            },
          },
          labeled("Role", role),
          labeled("Label", label),
          h("button", { type: "submit" }, "Create token"),
        ),
        shown,
        listBox,
      ),
    );
    await refresh();
  }
}

// A form field shown only while `by` has one of `values`.
function showFor(by: HTMLSelectElement, values: string[], el: HTMLElement): HTMLElement {
  const update = () => (el.hidden = !values.includes(by.value));
  by.addEventListener("change", update);
  update();
  return el;
}

function sessionTable(sessions: Session[], open: (id: number) => void): HTMLElement {
  return h(
    "table.data",
    { "data-testid": "session-list" },
    h("thead", {}, h("tr", {}, ...["#", "state", "method", "task", "source", "pace", "trials", "hits", "failures", "created", ""].map((t) => h("th", {}, t)))),
    h(
      "tbody",
      {},
      ...[...sessions].reverse().map((s) =>
        h(
          "tr",
          {},
          h("td", {}, String(s.id)),
          h(`td.state-${s.state}`, {}, s.state),
          h("td", {}, METHOD_LABEL[s.config.method]),
          h("td", {}, s.config.task),
          h("td", {}, s.config.source.kind),
          h("td", {}, s.config.pace),
          h("td", {}, `${s.counts.trials_done}/${s.config.n_trials}`),
          h("td", {}, String(s.counts.hits)),
          h("td", {}, String(s.counts.failures)),
          h("td", {}, s.created_utc.replace("T", " ").slice(0, 19)),
          h("td", {}, h("button.link", { "data-testid": "open-session", "data-session": String(s.id), onclick: () => open(s.id) }, "live view")),
        ),
      ),
    ),
  );
}

function resultsTable(task: Task, rows: (readonly [Method, ResultsAgg | null])[]): HTMLElement {
  return h(
    "table.data",
    { "data-testid": `results-${task}` },
    h("caption", {}, task === "single" ? "Single target (Tables I–II shape)" : "Multi target (Table III shape)"),
    h("thead", {}, h("tr", {}, ...["method", "trials", "hits", "reaching time (s)", "final distance (px)", "last-4 distance (px)", "successful deceleration", "failures", "tracking error (mm)"].map((t) => h("th", {}, t)))),
    h(
      "tbody",
      {},
      ...rows.map(([m, a]) =>
        h(
          "tr",
          {},
          h("td", {}, METHOD_LABEL[m]),
          h("td", {}, a ? String(a.n_trials) : "0"),
          h("td", {}, a ? String(a.n_hits) : "–"),
          h("td", {}, fmt(a?.reaching_time_s)),
          h("td", {}, fmt(a?.final_distance_px, 1)),
          h("td", {}, fmt(a?.last4_distance_px, 1)),
          h("td", {}, m === "proposed" ? pct(a?.deceleration_success) : "–"),
          h("td", {}, a ? String(a.failures) : "–"),
          h("td", {}, fmt(a?.tracking_error_mean_mm, 1)),
        ),
      ),
    ),
  );
}

// The calibration report: numbers, the Fig. 5a feature scatter and the eq. 9 speed curve.
function reportPanel(c: Calibration, r: CalibrationReport): HTMLElement {
  const sigma = r.sigma;
  const hi = r.features?.high ?? [];
  const lo = r.features?.low ?? [];
  // α spans decades (a few windows carry most of the power): log axis when all are positive.
  const logA = [...hi, ...lo].every((p) => p[1] > 0);
  const ay = (a: number) => (logA ? Math.log10(a) : a);
  const scatter = new Plot({ title: "Features by brightness (Fig. 5a)", xLabel: "ρ (canonical correlation)", yLabel: logA ? "log10 α (PSD)" : "α (PSD)", width: 440, height: 260 });
  scatter.series = [
    { label: `high (${hi.length})`, color: "#d0502f", xs: hi.map((p) => p[0]), ys: hi.map((p) => ay(p[1])), dots: true },
    { label: `low (${lo.length})`, color: "#2f6fd0", xs: lo.map((p) => p[0]), ys: lo.map((p) => ay(p[1])), dots: true },
  ];
  scatter.draw();
  const ds = Array.from({ length: 201 }, (_, i) => -1 + i / 100);
  const curve = new Plot({
    title: "Speed function (eq. 9)",
    xLabel: "d = P(high) − P(low)",
    yLabel: "speed (px/s)",
    width: 440,
    height: 260,
    xMin: -1,
    xMax: 1,
    yMin: V_LOW - 2,
    yMax: V_HIGH + 2,
    vLines: [{ x: sigma, color: "#999", label: "σ" }, { x: r.d_m, color: "#2fa04f", label: "d_m" }],
    hLines: [{ y: r.v_cons_px_s, color: "#2fa04f", label: "v_cons" }],
  });
  curve.series = [{ label: `σ = ${sigma.toFixed(2)}`, color: "#2f6fd0", xs: ds, ys: ds.map((d) => speedOfD(d, sigma)) }];
  curve.draw();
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
    h("div.plots", {}, scatter.canvas, curve.canvas),
  );
}
