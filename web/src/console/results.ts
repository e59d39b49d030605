// The results tab: the subject's means by method and task (Tables I–III shape), the Fig. 10/11
// bars, every trial, and the CSV of the steps.
import { barChart } from "../charts";
import { fmt, h, pct } from "../dom";
import { METHODS, TASKS, type Method, type ResultsAgg, type Subject, type Task, type Trial } from "../proto";
import { type ConsoleContext, METHOD_LABEL, headRow } from "./common";

export async function resultsTab(body: HTMLElement, s: Subject, ctx: ConsoleContext): Promise<void> {
  const [sum, trials] = await Promise.all([ctx.api.summary(s.id), ctx.api.trials({ subject_id: s.id })]);
  const csvBtn = h("button", {
    "data-testid": "csv-download",
    onclick: () =>
      ctx.notice.run(async () => {
        const csv = await ctx.api.trialsCsv({ subject_id: s.id });
        const url = URL.createObjectURL(new Blob([csv], { type: "text/csv" }));
        const a = h("a", { href: url, download: `reach-subject-${s.code}-steps.csv` });
        document.body.append(a);
        a.click();
        a.remove();
        setTimeout(() => URL.revokeObjectURL(url), 5000);
      }),
  }, "Download steps (CSV)");
  const tables = TASKS.map((task) => resultsTable(task, METHODS.map((m) => [m, sum.methods[m][task]] as const)));
  const get = (task: Task, f: (a: ResultsAgg) => number | null) => METHODS.map((m) => { const a = sum.methods[m][task]; return a ? f(a) : null; });
  const groups = (f: (a: ResultsAgg) => number | null) => TASKS.map((task, i) => ({ label: task, color: i ? "#d0902f" : "#2f6fd0", values: get(task, f) }));
  const cats = METHODS.map((m) => METHOD_LABEL[m]);
  const bars = [
    barChart("Reaching time (Fig. 10)", "s", cats, groups((a) => a.reaching_time_s), "method"),
    barChart("Final distance (Fig. 10)", "px", cats, groups((a) => a.final_distance_px), "method"),
    // Deceleration is the proposed method's criterion (method.md §9): the others have no bar.
    barChart("Successful deceleration (Fig. 11)", "fraction", cats, groups((a) => a.deceleration_success).map((g) => ({ ...g, values: g.values.map((v, i) => (METHODS[i] === "proposed" ? v : null)) })), "method"),
    barChart("Failures (Fig. 11)", "count", cats, groups((a) => a.failures), "method"),
  ];
  body.append(
    h("div.panel", {}, h("div.row", {}, h("h3", {}, "Results by method (means over ended trials)"), csvBtn), ...tables),
    h("div.panel.plots", {}, ...bars.map((b) => b.el)),
    h("div.panel", {}, h("h3", {}, `Trials (${trials.length})`), trialTable(trials)),
  );
}

function trialTable(trials: Trial[]): HTMLElement {
  return h(
    "table.data",
    { "data-testid": "trial-list" },
    headRow(["id", "session", "method", "task", "index", "attempt", "status", "reaching time (s)", "final dist (px)", "last-4 (px)", "decel", "failures", "track err (mm)"]),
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
  );
}

function resultsTable(task: Task, rows: (readonly [Method, ResultsAgg | null])[]): HTMLElement {
  return h(
    "table.data",
    { "data-testid": `results-${task}` },
    h("caption", {}, task === "single" ? "Single target (Tables I–II shape)" : "Multi target (Table III shape)"),
    headRow(["method", "trials", "hits", "reaching time (s)", "final distance (px)", "last-4 distance (px)", "successful deceleration", "failures", "tracking error (mm)"]),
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
