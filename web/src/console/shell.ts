// The operator console: sign-in, the header, the subject list and the subject
// view's tabs (calibration, models, sessions, results), or the tokens view for an admin. Each
// tab is a module of its own; this shell switches between them and cleans up after them.
import type { Api } from "../api";
import { login, logout } from "../auth";
import { clear, h } from "../dom";
import { Notice } from "../notice";
import type { Me, Subject } from "../proto";
import { calibrationTab } from "./calibration";
import type { ConsoleContext, SubjectTab } from "./common";
import { modelsTab } from "./models";
import { resultsTab } from "./results";
import { sessionsTab } from "./sessions";
import { SubjectList, subjectHeader } from "./subjects";
import { tokensView } from "./tokens";

type Tab = "calibration" | "models" | "sessions" | "results";
const TABS: [Tab, string, SubjectTab][] = [
  ["calibration", "Calibration", calibrationTab],
  ["models", "Models", modelsTab],
  ["sessions", "Sessions", sessionsTab],
  ["results", "Results", resultsTab],
];

export async function consolePage(root: HTMLElement): Promise<void> {
  const { api, token, me } = await login(root, "SSVEP Reach — operator console");
  new Console(root, api, token, me);
}

class Console {
  private subject: Subject | null = null;
  private tab: Tab = "calibration";
  private readonly main = h("main.main", {});
  private readonly subjects: SubjectList;
  private readonly ctx: ConsoleContext;
  private cleanups: (() => void)[] = [];

  constructor(root: HTMLElement, api: Api, token: string, me: Me) {
    this.ctx = { api, token, me, canWrite: me.role !== "supervisor", notice: new Notice(), onLeave: (fn) => this.cleanups.push(fn), rerender: () => this.render() };
    this.subjects = new SubjectList(this.ctx, () => this.subject, (s) => this.select(s));
    root.append(
      h(
        "header.top",
        {},
        h("h1", {}, "SSVEP Reach"),
        h("span.muted", {}, "operator console"),
        h("span.spacer", {}),
        h("a", { href: "/stimulus", target: "_blank" }, "Stimulus screen (free run)"),
        h("a", { href: "/supervisor", target: "_blank" }, "Supervisor view"),
        me.role === "admin" ? h("button.secondary", { onclick: () => void this.showTokens() }, "Tokens") : null,
        h("span.badge", { "data-testid": "role" }, `${me.label} · ${me.role}`),
        h("button.secondary", { onclick: logout }, "Sign out"),
      ),
      this.ctx.notice.el,
      h("div.layout", {}, this.subjects.el, this.main),
    );
    this.main.append(h("p.muted", {}, "Choose or create a subject."));
    void this.subjects.load();
  }

  private select(s: Subject): void {
    this.subject = s;
    void this.subjects.load();
    this.render();
  }

  // The view is replaced: close what the previous one left running.
  private leave(): void {
    const fns = this.cleanups;
    this.cleanups = [];
    for (const fn of fns) fn();
    clear(this.main);
  }

  private render(): void {
    this.leave();
    const s = this.subject;
    if (!s) return;
    const body = h("div.tab-body", {});
    this.main.append(
      subjectHeader(s, this.ctx, {
        changed: () => this.subjects.load(),
        deleted: async () => {
          this.subject = null;
          await this.subjects.load();
          this.render();
          this.main.append(h("p.muted", {}, "Choose or create a subject."));
        },
      }),
      h("div.tabs", {}, ...TABS.map(([t, label]) => h("button", { class: t === this.tab ? "tab active" : "tab", "data-tab": t, onclick: () => { this.tab = t; this.render(); } }, label))),
      body,
    );
    const tab = TABS.find(([t]) => t === this.tab);
    // A tab that cannot load says why in the notice area.
    if (tab) void this.ctx.notice.run(() => tab[2](body, s, this.ctx));
  }

  private async showTokens(): Promise<void> {
    this.leave();
    this.subject = null;
    void this.subjects.load();
    await this.ctx.notice.run(() => tokensView(this.main, this.ctx));
  }
}
