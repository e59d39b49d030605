// Subjects: the side list with the "New subject" form, and the subject view's header (edit,
// delete).
import { h } from "../dom";
import type { Subject } from "../proto";
import type { ConsoleContext } from "./common";

export class SubjectList {
  readonly el: HTMLElement;
  private subjects: Subject[] = [];
  private readonly list = h("ul.subject-list", { "data-testid": "subject-list" });

  constructor(
    private readonly ctx: ConsoleContext,
    private readonly current: () => Subject | null,
    private readonly choose: (s: Subject) => void,
  ) {
    const code = h("input", { name: "code", placeholder: "S01", required: true, pattern: "[A-Za-z0-9_.\\-]{1,64}", "data-testid": "subject-code" });
    const notes = h("input", { name: "notes", placeholder: "notes (optional)", "data-testid": "subject-notes" });
    const createForm = h(
      "form.stack",
      {
        onsubmit: ctx.notice.submit(async () => {
          const s = await ctx.api.createSubject({ code: code.value.trim(), ...(notes.value.trim() ? { notes: notes.value.trim() } : {}) });
          code.value = "";
          notes.value = "";
          await this.load();
          this.choose(s);
          ctx.notice.ok(`Subject ${s.code} created.`);
        }),
      },
      h("h3", {}, "New subject"),
      code,
      notes,
      h("button", { type: "submit", "data-testid": "create-subject" }, "Create"),
    );
    this.el = h("nav.side", {}, h("h3", {}, "Subjects"), this.list, ctx.canWrite ? createForm : null);
  }

  async load(): Promise<void> {
    await this.ctx.notice.run(async () => {
      this.subjects = await this.ctx.api.subjects();
    });
    const active = this.current()?.id;
    this.list.replaceChildren(
      ...this.subjects.map((s) =>
        h("li", {}, h("button.link", { class: s.id === active ? "link active" : "link", "data-testid": "subject-item", "data-code": s.code, onclick: () => this.choose(s) }, s.code)),
      ),
    );
  }
}

// "Subject S01", its notes, Edit (inline form) and Delete.
export function subjectHeader(s: Subject, ctx: ConsoleContext, on: { changed: () => Promise<void>; deleted: () => Promise<void> }): HTMLElement {
  const box = h("div.subject-head", {});
  const show = () => {
    box.replaceChildren(
      ...[
        h("h2", { "data-testid": "subject-title" }, `Subject ${s.code}`),
        h("span.muted", {}, s.notes || "no notes"),
        ctx.canWrite ? h("button.secondary", { onclick: edit }, "Edit") : null,
        ctx.canWrite ? h("button.secondary", { onclick: remove }, "Delete") : null,
      ].filter((x): x is HTMLElement => x !== null),
    );
  };
  const remove = async () => {
    if (!window.confirm(`Delete subject ${s.code} with all its recordings, models, sessions and trials?`)) return;
    await ctx.notice.run(async () => {
      await ctx.api.deleteSubject(s.id);
      ctx.notice.ok(`Subject ${s.code} deleted.`);
      await on.deleted();
    });
  };
  const edit = () => {
    const code = h("input", { value: s.code, name: "code" });
    const notes = h("input", { value: s.notes, name: "notes", size: 40 });
    box.replaceChildren(
      h(
        "form.inline",
        {
          onsubmit: ctx.notice.submit(async () => {
            Object.assign(s, await ctx.api.patchSubject(s.id, { code: code.value.trim(), notes: notes.value }));
            await on.changed();
            show();
          }),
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
