// The models tab: the subject's model versions, which one is active, and activating another.
import { h } from "../dom";
import type { ModelSummary, Subject } from "../proto";
import { type ConsoleContext, headRow, utc } from "./common";

export async function modelsTab(body: HTMLElement, s: Subject, ctx: ConsoleContext): Promise<void> {
  const models = await ctx.api.models(s.id);
  const activate = (m: ModelSummary) =>
    h("button.secondary", {
      onclick: () =>
        ctx.notice.run(async () => {
          await ctx.api.activateModel(s.id, m.id);
          ctx.notice.ok(`Model v${m.version} is now active.`);
          ctx.rerender();
        }),
    }, "Activate");
  body.append(
    h(
      "div.panel",
      {},
      h("h3", {}, "Models"),
      models.length === 0 ? h("p.muted", {}, "No model yet: run a calibration.") : null,
      h(
        "table.data",
        { "data-testid": "model-list" },
        headRow(["version", "id", "calibration", "created", "active", ""]),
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
              h("td", {}, utc(m.created_utc)),
              h("td", {}, m.active ? h("span.badge.state-running", {}, "active") : ""),
              h("td", {}, !m.active && ctx.canWrite ? activate(m) : null),
            ),
          ),
        ),
      ),
    ),
  );
}
