// The console's notice area (under the header): what an action did, or why it failed. Every
// failure the console shows goes through Notice.error: the server's error code and message with
// the field it names ("validation.invalid: must be 1..50 (n_trials)"), and the code and field
// as data attributes (data-error-code, data-error-field) for tests and styling.
import { ApiError, errorText } from "./api";
import { h } from "./dom";

export class Notice {
  readonly el = h("div.flash", { "data-testid": "flash" });

  ok(text: string): void {
    this.set(text, "ok", null);
  }

  error(e: unknown): void {
    this.set(errorText(e), "error", e instanceof ApiError ? e : null);
  }

  // Runs `action`; a failure is shown here instead of being thrown.
  async run(action: () => Promise<unknown>): Promise<void> {
    try {
      await action();
    } catch (e) {
      this.error(e);
    }
  }

  // A form's submit handler: no page load, then `action` as run() does it.
  submit(action: () => Promise<unknown>): (ev: Event) => void {
    return (ev: Event) => {
      ev.preventDefault();
      void this.run(action);
    };
  }

  private set(text: string, kind: "ok" | "error", err: ApiError | null): void {
    this.el.textContent = text;
    this.el.className = `flash ${kind}`;
    if (err) this.el.dataset.errorCode = err.code;
    else delete this.el.dataset.errorCode;
    if (err?.field) this.el.dataset.errorField = err.field;
    else delete this.el.dataset.errorField;
  }
}
