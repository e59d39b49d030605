// One WebSocket to /ws/sessions/{id} or /ws/calibrations/{id} (proto/README.md): the token is
// offered as the subprotocol "bearer.<token>" next to "reach.v1", so it is in no URL. After a
// drop it reconnects by itself with a capped backoff and says so through onStatus.
import type { ClientMessage, ServerMessage } from "./proto";

export type LinkStatus = "connecting" | "open" | "reconnecting" | "closed";

export interface LiveOptions {
  onMessage: (m: ServerMessage) => void;
  onStatus?: (s: LinkStatus, detail: string) => void;
  reconnect?: boolean; // default true
}

// Close codes after which retrying cannot help (revoked token, policy, message too big).
const FINAL_CODES = new Set([1008, 1009, 4001]);

export class LiveSocket {
  private ws: WebSocket | null = null;
  private closedByUs = false;
  private attempt = 0;
  private timer: number | undefined;
  private pingTimer: number | undefined;
  status: LinkStatus = "connecting";
  received = 0;

  constructor(
    private readonly path: string, // "/ws/sessions/3"
    private readonly token: string,
    private readonly opts: LiveOptions,
  ) {
    this.open();
  }

  private url(): string {
    const scheme = location.protocol === "https:" ? "wss" : "ws";
    return `${scheme}://${location.host}${this.path}`;
  }

  private setStatus(s: LinkStatus, detail = ""): void {
    this.status = s;
    this.opts.onStatus?.(s, detail);
  }

  private open(): void {
    this.setStatus(this.attempt === 0 ? "connecting" : "reconnecting", this.attempt ? `attempt ${this.attempt}` : "");
    const ws = new WebSocket(this.url(), ["reach.v1", `bearer.${this.token}`]);
    this.ws = ws;
    ws.onopen = () => {
      this.attempt = 0;
      this.setStatus("open");
      // Keep the connection from idling out (server closes after 60 s of silence).
      window.clearInterval(this.pingTimer);
      this.pingTimer = window.setInterval(() => this.send({ type: "ping" }), 15000);
    };
    ws.onmessage = (ev: MessageEvent) => {
      if (typeof ev.data !== "string") return;
      let m: ServerMessage;
      try {
        m = JSON.parse(ev.data) as ServerMessage;
      } catch {
        return;
      }
      this.received++;
      this.opts.onMessage(m);
    };
    ws.onclose = (ev: CloseEvent) => {
      window.clearInterval(this.pingTimer);
      if (this.ws !== ws) return;
      this.ws = null;
      if (this.closedByUs || this.opts.reconnect === false || FINAL_CODES.has(ev.code)) {
        this.setStatus("closed", ev.code ? `closed (${ev.code}${ev.reason ? ` ${ev.reason}` : ""})` : "closed");
        return;
      }
      this.attempt++;
      const delay = Math.min(10000, 500 * 2 ** Math.min(this.attempt - 1, 5));
      this.setStatus("reconnecting", `retry in ${(delay / 1000).toFixed(1)} s`);
      this.timer = window.setTimeout(() => this.open(), delay);
    };
    // onerror is always followed by onclose; nothing to do here.
    ws.onerror = () => undefined;
  }

  get isOpen(): boolean {
    return this.ws !== null && this.ws.readyState === WebSocket.OPEN;
  }

  send(m: ClientMessage): boolean {
    if (!this.isOpen || !this.ws) return false;
    this.ws.send(JSON.stringify(m));
    return true;
  }

  // Drop the connection without giving up: used by tests and by "reconnect now".
  kick(): void {
    this.ws?.close(4000, "client reconnect");
  }

  close(): void {
    this.closedByUs = true;
    window.clearTimeout(this.timer);
    window.clearInterval(this.pingTimer);
    this.ws?.close(1000, "bye");
    this.ws = null;
  }
}
