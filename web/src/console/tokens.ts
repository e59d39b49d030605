// The tokens view (admin): create a token for a role (shown once), list and revoke them.
import { h, labeled, select } from "../dom";
import type { Role } from "../proto";
import { type ConsoleContext, headRow } from "./common";

export async function tokensView(main: HTMLElement, ctx: ConsoleContext): Promise<void> {
  const role = select("role", [["supervisor", "supervisor"], ["operator", "operator"], ["admin", "admin"]], "supervisor");
  const label = h("input", { name: "label", placeholder: "label, e.g. colleague", required: true });
  const shown = h("div", {});
  const listBox = h("div", {});
  const revoke = (id: number) =>
    h("button.secondary", {
      onclick: () =>
        ctx.notice.run(async () => {
          await ctx.api.revokeToken(id);
          await refresh();
        }),
    }, "Revoke");
  const refresh = async () => {
    const tokens = await ctx.api.tokens();
    listBox.replaceChildren(
      h(
        "table.data",
        {},
        headRow(["#", "role", "label", "created", "revoked", ""]),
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
              h("td", {}, !t.revoked_utc && t.id !== ctx.me.token_id ? revoke(t.id) : null),
            ),
          ),
        ),
      ),
    );
  };
  main.append(
    h(
      "div.panel",
      {},
      h("h2", {}, "Access tokens"),
      h(
        "form.form-row",
        {
          onsubmit: ctx.notice.submit(async () => {
            const t = await ctx.api.createToken(role.value as Role, label.value.trim());
            shown.replaceChildren(h("p", {}, `New ${t.role} token (shown once, give it to its holder):`), h("code.token", { "data-testid": "new-token" }, t.token));
            await refresh();
          }),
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
