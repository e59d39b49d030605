// What the console's tabs share: the context the shell gives them, and small form helpers.
import type { Api } from "../api";
import { h, select } from "../dom";
import type { Notice } from "../notice";
import type { Me, Method, Subject } from "../proto";

export interface ConsoleContext {
  readonly api: Api;
  readonly token: string;
  readonly me: Me;
  readonly canWrite: boolean; // operators and admins; a supervisor only looks
  readonly notice: Notice; // the notice area: ok(text), error(e) for every failure
  onLeave(cleanup: () => void): void; // run when this view is replaced (sockets, timers, live views)
  rerender(): void; // draw the current tab again
}

// A tab of the subject view: fills `body` for subject `s`.
export type SubjectTab = (body: HTMLElement, s: Subject, ctx: ConsoleContext) => Promise<void>;

export const METHOD_LABEL: Record<Method, string> = { proposed: "Proposed", dav: "DAV", dv: "DV" };

export const utc = (iso: string): string => iso.replace("T", " ").slice(0, 19);

export const headRow = (labels: string[]): HTMLElement => h("thead", {}, h("tr", {}, ...labels.map((t) => h("th", {}, t))));

// A form field shown only while `by` has one of `values`.
export function showFor(by: HTMLSelectElement, values: string[], el: HTMLElement): HTMLElement {
  const update = () => (el.hidden = !values.includes(by.value));
  by.addEventListener("change", update);
  update();
  return el;
}

// The subject's recordings (for the "recording" sources), newest first.
export async function recordingSelect(ctx: ConsoleContext, s: Subject): Promise<HTMLSelectElement> {
  let recs: { id: number; label: string }[] = [];
  try {
    recs = (await ctx.api.recordings(s.id)).reverse().map((r) => ({ id: r.id, label: `#${r.id} · ${r.origin} · ${r.format} · ${(r.n_samples / r.srate_hz).toFixed(0)} s` }));
  } catch {
    /* listed as none */
  }
  return select("recording_id", recs.length ? recs.map((r): [string, string] => [String(r.id), r.label]) : [["", "none"]]);
}
