// REST client for /api/v1 (proto/openapi.yaml). The token travels only in the Authorization
// header, never in a URL.
import type {
  Calibration, CalibrationAccepted, CalibrationCreateRequest, ErrorBody, Health, Id, Me, Model,
  ModelSummary, Page, ResultsSummary, Session, SessionAction, SessionCreateRequest, SessionState,
  Recording, Subject, SubjectCreateRequest, SubjectPatchRequest, Token, TokenCreated, Trial, TrialDetail, EventItem, Role,
} from "./proto";

export class ApiError extends Error {
  constructor(
    readonly status: number,
    readonly code: string,
    message: string,
    readonly field: string | null = null,
  ) {
    super(message);
  }
}

type Query = Record<string, string | number | undefined>;

function qs(q: Query = {}): string {
  const p = new URLSearchParams();
  for (const [k, v] of Object.entries(q)) if (v !== undefined && v !== "") p.set(k, String(v));
  const s = p.toString();
  return s ? `?${s}` : "";
}

export class Api {
  constructor(private readonly token: string) {}

  async raw(method: string, path: string, body?: unknown): Promise<Response> {
    const headers: Record<string, string> = { Authorization: `Bearer ${this.token}` };
    const init: RequestInit = { method, headers, cache: "no-store" };
    if (body !== undefined) {
      headers["Content-Type"] = "application/json";
      init.body = JSON.stringify(body);
    }
    const res = await fetch(path, init);
    if (!res.ok) {
      let err: ErrorBody["error"] = { code: "http.error", message: `${res.status} ${res.statusText}`, field: null };
      try {
        const j = (await res.json()) as Partial<ErrorBody>;
        if (j.error) err = j.error;
      } catch {
        /* not JSON: keep the status line */
      }
      throw new ApiError(res.status, err.code, err.message, err.field);
    }
    return res;
  }

  async json<T>(method: string, path: string, body?: unknown): Promise<T> {
    const res = await this.raw(method, `/api/v1${path}`, body);
    return res.status === 204 ? (undefined as T) : ((await res.json()) as T);
  }

  // Every page of a list (ascending id, `next` as `after`).
  async all<T>(path: string, q: Query = {}): Promise<T[]> {
    const out: T[] = [];
    let after: number | undefined;
    for (let guard = 0; guard < 100; ++guard) {
      const page = await this.json<Page<T>>("GET", path + qs({ ...q, limit: 500, after }));
      out.push(...page.items);
      if (page.next === null) break;
      after = page.next;
    }
    return out;
  }

  health = () => this.json<Health>("GET", "/health");
  me = () => this.json<Me>("GET", "/me");
  tokens = () => this.all<Token>("/tokens");
  createToken = (role: Role, label: string) => this.json<TokenCreated>("POST", "/tokens", { role, label });
  revokeToken = (id: Id) => this.json<void>("DELETE", `/tokens/${id}`);

  subjects = () => this.all<Subject>("/subjects");
  createSubject = (b: SubjectCreateRequest) => this.json<Subject>("POST", "/subjects", b);
  patchSubject = (id: Id, b: SubjectPatchRequest) => this.json<Subject>("PATCH", `/subjects/${id}`, b);
  deleteSubject = (id: Id) => this.json<void>("DELETE", `/subjects/${id}`);

  recordings = (subject: Id) => this.all<Recording>(`/subjects/${subject}/recordings`);
  calibrations = (subject: Id) => this.all<Calibration>(`/subjects/${subject}/calibrations`);
  calibration = (id: Id) => this.json<Calibration>("GET", `/calibrations/${id}`);
  startCalibration = (subject: Id, b: CalibrationCreateRequest) =>
    this.json<CalibrationAccepted>("POST", `/subjects/${subject}/calibrations`, b);

  models = (subject: Id) => this.all<ModelSummary>(`/subjects/${subject}/models`);
  model = (id: Id) => this.json<Model>("GET", `/models/${id}`);
  activateModel = (subject: Id, model: Id) =>
    this.json<ModelSummary>("POST", `/subjects/${subject}/models/${model}/activate`);

  sessions = (q: { subject_id?: Id; state?: SessionState } = {}) => this.all<Session>("/sessions", q);
  session = (id: Id) => this.json<Session>("GET", `/sessions/${id}`);
  createSession = (b: SessionCreateRequest) => this.json<Session>("POST", "/sessions", b);
  control = (id: Id, action: SessionAction) => this.json<Session>("POST", `/sessions/${id}/${action}`);

  trials = (q: { subject_id?: Id; session_id?: Id } = {}) => this.all<Trial>("/trials", q);
  trial = (id: Id) => this.json<TrialDetail>("GET", `/trials/${id}`);
  summary = (subject?: Id) => this.json<ResultsSummary>("GET", `/results/summary${qs({ subject_id: subject })}`);
  events = (session?: Id) => this.all<EventItem>("/events", { session_id: session });

  // The whole CSV of the filtered trials, every page joined under one header row.
  async trialsCsv(q: { subject_id?: Id; session_id?: Id } = {}): Promise<string> {
    let text = "";
    let after: string | null = null;
    for (let guard = 0; guard < 1000; ++guard) {
      const res = await this.raw("GET", `/api/v1/trials.csv${qs({ ...q, limit: 500, after: after ?? undefined })}`);
      const body = await res.text();
      if (!text) text = body;
      else text += body.slice(body.indexOf("\n") + 1); // drop the repeated header row
      after = res.headers.get("X-Next-After");
      if (!after) break;
    }
    return text;
  }
}

export function errorText(e: unknown): string {
  if (e instanceof ApiError) return `${e.code}: ${e.message}${e.field ? ` (${e.field})` : ""}`;
  return e instanceof Error ? e.message : String(e);
}
