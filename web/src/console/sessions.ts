// The sessions tab: create a session (model, method, task, source, robot, pace), the subject's
// sessions, and the live view of one with its controls (start, pause, resume, stop).
import { h, labeled, select } from "../dom";
import { LiveView } from "../liveview";
import { METHODS, TASKS, type Method, type ModelSummary, type Pace, type Session, type SessionCreateRequest, type Subject, type Task } from "../proto";
import { type ConsoleContext, METHOD_LABEL, headRow, recordingSelect, showFor, utc } from "./common";

export async function sessionsTab(body: HTMLElement, s: Subject, ctx: ConsoleContext): Promise<void> {
  let models: ModelSummary[] = [];
  await ctx.notice.run(async () => {
    models = await ctx.api.models(s.id);
  });
  const model = select("model_id", [["", "active model"], ...[...models].reverse().map((m): [string, string] => [String(m.id), `v${m.version} (#${m.id})${m.active ? " · active" : ""}`])]);
  const method = select("method", METHODS.map((m): [string, string] => [m, METHOD_LABEL[m]]), "proposed");
  const task = select("task", TASKS.map((t): [string, string] => [t, t === "single" ? "single target" : "multi target (3)"]), "single");
  const source = select("source", [["virtual", "virtual subject"], ["gaze", "pointer as gaze"], ["stream", "live EEG stream"], ["recording", "replay a recording"]], "virtual");
  const recording = await recordingSelect(ctx, s);
  const seed = h("input", { type: "number", name: "subject_seed", value: "1", min: "0" });
  const robot = select("robot", [["sim", "simulated UR5"], ["ur", "real UR5"]], "sim");
  const pace = select("pace", [["realtime", "real time"], ["fast", "fast"]], "realtime");
  const nTrials = h("input", { type: "number", name: "n_trials", min: "1", max: "50", placeholder: "default" });
  const rngSeed = h("input", { type: "number", name: "seed", min: "0", placeholder: "random" });
  const autostart = h("input", { type: "checkbox", name: "autostart", checked: true });
  const liveBox = h("div", {});
  const listBox = h("div", {});
  let live: LiveView | null = null;
  ctx.onLeave(() => live?.dispose());
  const open = (id: number) => {
    live?.dispose();
    live = new LiveView(ctx.api, ctx.token, id, { controls: ctx.canWrite, onState: () => void refresh() });
    liveBox.replaceChildren(live.el);
  };
  const refresh = () =>
    ctx.notice.run(async () => {
      listBox.replaceChildren(sessionTable(await ctx.api.sessions({ subject_id: s.id }), open));
    });
  const form = h(
    "form.form-grid",
    {
      onsubmit: ctx.notice.submit(async () => {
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
        const ss = await ctx.api.createSession(req);
        ctx.notice.ok(`Session #${ss.id} ${ss.state}.`);
        await refresh();
        open(ss.id);
      }),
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
  if (ctx.canWrite) body.append(h("div.panel", {}, h("h3", {}, "New session"), form));
  body.append(
    h("div.panel", {}, h("div.row", {}, h("h3", {}, "Sessions"), h("button.secondary", { onclick: () => void refresh() }, "Refresh")), listBox),
    liveBox,
  );
  await refresh();
}

function sessionTable(sessions: Session[], open: (id: number) => void): HTMLElement {
  return h(
    "table.data",
    { "data-testid": "session-list" },
    headRow(["#", "state", "method", "task", "source", "pace", "trials", "hits", "failures", "created", ""]),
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
          h("td", {}, utc(s.created_utc)),
          h("td", {}, h("button.link", { "data-testid": "open-session", "data-session": String(s.id), onclick: () => open(s.id) }, "live view")),
        ),
      ),
    ),
  );
}
