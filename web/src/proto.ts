// Types of everything that crosses the wire, hand-written from ../proto/ (openapi.yaml,
// schemas/*.json, ws/*.schema.json). One module so the pages cannot disagree. Field names are
// the contract's (snake_case); screen points are [x, y] px in the 1060 x 620 workspace.

export type Id = number;
export type Utc = string; // ISO-8601 ending in Z
export type Vec2 = [number, number];
export type Vec3 = [number, number, number];
export type Vec6 = [number, number, number, number, number, number];

export type Role = "admin" | "operator" | "supervisor";
export type Method = "proposed" | "dav" | "dv";
export type Task = "single" | "multi";
export type Pace = "realtime" | "fast";
export type SessionState = "created" | "running" | "paused" | "stopped" | "finished" | "aborted" | "failed";
export type TrialStatus = "running" | "hit" | "failed" | "aborted";
export type CalibrationStatus = "running" | "done" | "failed";
export type CalibrationPhase = "lead_in" | "cue" | "flicker" | "rest" | "done";
export type Level = "info" | "warning" | "error";
export type Direction = "up" | "right" | "down" | "left";

export const METHODS: readonly Method[] = ["proposed", "dav", "dv"];
export const TASKS: readonly Task[] = ["single", "multi"];
export const TERMINAL_STATES: readonly SessionState[] = ["stopped", "finished", "aborted", "failed"];

// ---- REST bodies (schemas/*.json) ----

export interface ErrorBody {
  error: { code: string; message: string; field: string | null };
}
export interface StoredError {
  code: string;
  message: string;
  field?: string | null;
}
export interface Page<T> {
  items: T[];
  next: Id | null;
}
export interface Health {
  status: "ok";
  version: string;
}
export interface Me {
  role: Role;
  label: string;
  token_id: Id;
  server_id: string; // the server that answered
}
export interface Token {
  id: Id;
  role: Role;
  label: string;
  created_utc: Utc;
  revoked_utc: Utc | null;
}
export interface TokenCreated {
  id: Id;
  role: Role;
  label: string;
  created_utc: Utc;
  token: string;
}
export interface Subject {
  id: Id;
  code: string;
  notes: string;
  created_utc: Utc;
  updated_utc: Utc;
}
export interface SubjectCreateRequest {
  code: string;
  notes?: string;
}
export type SubjectPatchRequest = Partial<SubjectCreateRequest>;

export type CalibrationSource =
  | { kind: "virtual"; subject_seed: number }
  | { kind: "stream" }
  | { kind: "recording"; recording_id: Id };
export interface CalibrationCreateRequest {
  source: CalibrationSource;
  window_s?: number; // 0.5..4, default 1
  pace?: Pace;
}
export interface CalibrationAccepted {
  id: Id;
  status: CalibrationStatus;
  ws: string;
}
export interface CalibrationProgress {
  phase: CalibrationPhase;
  block: number;
  trial: number;
  n_blocks: number;
  n_trials_per_block: number;
  fraction: number;
  stimulus?: number;
}
// report_to_json of the calib module plus the keys the contract requires.
export interface CalibrationReport {
  n_components: number;
  sigma: number;
  v_cons_px_s: number;
  brightness_accuracy: number;
  cca_accuracy: number;
  d_m: number;
  K?: number;
  v_cons?: number;
  cca_accuracy_per_block?: { block: number; acc?: number; accuracy?: number; windows?: number; n_windows?: number }[];
  grid?: { K: number; sigma: number; acc: number }[];
  features?: { high: Vec2[]; low: Vec2[] }; // [rho, alpha] per window (Fig. 5a)
  n_windows?: number;
  n_feature_windows?: number;
  [key: string]: unknown;
}
export interface Calibration {
  id: Id;
  subject_id: Id;
  status: CalibrationStatus;
  request: { source: CalibrationSource; window_s: number; pace: Pace };
  progress: CalibrationProgress;
  report: CalibrationReport | null;
  model_id: Id | null;
  recording_id: Id | null;
  error: StoredError | null;
  created_utc: Utc;
  finished_utc: Utc | null;
  owner: string | null; // the server that runs (ran) it
}
export interface ModelSummary {
  id: Id;
  subject_id: Id;
  version: number;
  active: boolean;
  calibration_id: Id | null;
  created_utc: Utc;
}
export interface Model extends ModelSummary {
  model: Record<string, unknown>;
}
export interface Recording {
  id: Id;
  subject_id: Id;
  origin: "calibration" | "upload";
  format: string;
  bytes: number;
  sha256: string;
  srate_hz: number;
  n_channels: number;
  n_samples: number;
  meta: Record<string, unknown>;
  created_utc: Utc;
}

export type SessionSource =
  | { kind: "virtual"; subject_seed?: number }
  | { kind: "gaze"; subject_seed?: number }
  | { kind: "stream" }
  | { kind: "recording"; recording_id: Id };
export interface SessionCreateRequest {
  subject_id: Id;
  model_id?: Id;
  method: Method;
  task: Task;
  targets?: Vec2[] | Vec2[][];
  n_trials?: number;
  source: SessionSource;
  robot?: "sim" | "ur";
  pace?: Pace;
  seed?: number;
  autostart?: boolean;
}
export interface SessionCounts {
  trials_done: number;
  hits: number;
  failures: number;
  steps: number;
  current_trial: number;
  current_attempt: number;
  t_s: number;
}
export interface Session {
  id: Id;
  subject_id: Id;
  model_id: Id;
  state: SessionState;
  config: Required<Omit<SessionCreateRequest, "targets">> & { targets: Vec2[] | Vec2[][] };
  error: StoredError | null;
  created_utc: Utc;
  started_utc: Utc | null;
  ended_utc: Utc | null;
  recording_id: Id | null;
  owner: string | null; // the server that runs (ran) it
  owner_url: string | null; // where that server is reached while the session is live there
  ws: string;
  counts: SessionCounts;
}
export type SessionAction = "start" | "pause" | "resume" | "stop";

export interface TrialMetrics {
  status: "hit" | "failed" | "aborted";
  reaching_time_s: number | null;
  final_distance_px: number;
  last4_distance_px: number;
  deceleration_success: boolean | null;
  failures: number;
  targets_hit: number;
  n_steps: number;
  tracking_error_mean_mm: number;
  tracking_error_final_mm: number;
  tracking_error_mean_norm: number;
  tracking_error_final_norm: number;
}
export interface StepFields {
  k: number;
  t: number; // trial time at the end of the step, s
  class: number; // 0 up, 1 right, 2 down, 3 left; -1 skipped
  rho: [number, number, number, number];
  alpha: number;
  d: number;
  speed: number; // px/s
  velocity: Vec2; // px/s
  cursor: Vec2;
  target: Vec2;
  robot_tcp: Vec3; // mm, base frame
  projected: Vec2; // mm
  tracking_error_mm: number;
}
export interface Trial {
  id: Id;
  session_id: Id;
  subject_id: Id;
  method: Method;
  task: Task;
  index: number;
  attempt: number;
  status: TrialStatus;
  targets: Vec2[];
  metrics: TrialMetrics | null;
  start_t_s: number;
  end_t_s: number | null;
  created_utc: Utc;
}
export interface TrialDetail extends Trial {
  steps: StepFields[];
}
export interface ResultsAgg {
  n_trials: number;
  n_hits: number;
  reaching_time_s: number | null;
  final_distance_px: number | null;
  last4_distance_px: number | null;
  deceleration_success: number | null;
  failures: number;
  tracking_error_mean_mm: number | null;
}
export interface ResultsSummary {
  subject_id: Id | null;
  methods: Record<Method, Record<Task, ResultsAgg | null>>;
}
export interface EventItem {
  id: Id;
  session_id: Id | null;
  level: Level;
  kind: string;
  message: string;
  data: Record<string, unknown>;
  created_utc: Utc;
}

// ---- WebSocket messages (ws/*.schema.json) ----

export interface StimulusInfo {
  index: number; // 2*cls + (low ? 1 : 0)
  cls: number;
  direction: Direction;
  freq_hz: number;
  luminance: number; // peak grey level
}
export interface Board {
  x_min_m: number;
  x_max_m: number;
  y_min_m: number;
  y_max_m: number;
  surface_z_m: number;
}
export interface HelloMsg {
  type: "hello";
  role: Role;
  pace: Pace;
  workspace: { width_px: number; height_px: number };
  board: Board;
  stimuli: StimulusInfo[];
  refresh_hint_hz: number;
  server_version: string;
  source?: "virtual" | "gaze" | "stream" | "recording";
  // session connections
  session_id?: Id;
  method?: Method;
  task?: Task;
  state?: SessionState;
  cursor_radius_px?: number;
  target_radius_px?: number;
  step_s?: number;
  state_rate_hz?: number;
  // calibration connections
  calibration_id?: Id;
  status?: CalibrationStatus;
}
export interface SessionMsg {
  type: "session";
  state: SessionState;
  reason: string;
}
export interface StateMsg {
  type: "state";
  t: number;
  phase: "lead_in" | "rest" | "moving" | "done" | "cue" | "flicker";
  session_state: SessionState;
  trial_index: number;
  attempt: number;
  target_index: number;
  n_trials: number;
  trial_t: number;
  cursor: Vec2;
  target: Vec2 | null;
  velocity: Vec2;
  sent_ms?: number;
}
export interface StepMsg extends StepFields {
  type: "step";
  trial_id: Id | null;
  trial_index: number;
  attempt: number;
}
export interface ArmFlags {
  moving: boolean;
  at_boundary: boolean;
  speed_capped: boolean;
  joint_speed_scaled: boolean;
  watchdog_tripped: boolean;
  near_singularity: boolean;
  at_joint_limit: boolean;
  disconnected: boolean;
}
export interface ArmMsg {
  type: "arm";
  t: number;
  q: Vec6; // rad
  qd: Vec6; // rad/s
  tcp: { position_mm: Vec3; quaternion_wxyz: [number, number, number, number] };
  tcp_speed_mm_s: number;
  flags: ArmFlags;
}
export interface CalibrationMsg {
  type: "calibration";
  calibration_id: Id;
  phase: CalibrationPhase;
  block: number;
  trial: number;
  stimulus: number; // -1 none
  n_blocks: number;
  n_trials_per_block: number;
  fraction: number;
  status: CalibrationStatus;
  model_id?: Id;
  error?: { code: string; message: string };
}
export interface TrialMsg {
  type: "trial";
  event: "started" | "ended";
  trial_id: Id;
  trial_index: number;
  attempt: number;
  targets: Vec2[];
  status?: TrialStatus;
  metrics?: TrialMetrics | null;
}
export interface AlertMsg {
  type: "alert";
  kind: string;
  level: Level;
  message: string;
  t: number;
}
export interface WsErrorMsg {
  type: "error";
  code: string;
  message: string;
  field: string | null;
}
export interface PongMsg {
  type: "pong";
}
export type ServerMessage =
  | HelloMsg
  | SessionMsg
  | StateMsg
  | StepMsg
  | ArmMsg
  | CalibrationMsg
  | TrialMsg
  | AlertMsg
  | WsErrorMsg
  | PongMsg;

export interface GazeMsg {
  type: "gaze";
  stimulus: number | null;
}
export interface FramesMsg {
  type: "frames";
  refresh_hz: number;
  frames: number;
  dropped: number;
  intervals_ms: { mean: number; sd: number; p99: number; max: number };
}
export interface ControlMsg {
  type: "control";
  action: SessionAction;
}
export interface PingMsg {
  type: "ping";
}
export type ClientMessage = GazeMsg | FramesMsg | ControlMsg | PingMsg;

// The default stimulus set (method.md §1), used before a hello arrives and in free-run mode.
export const DEFAULT_STIMULI: StimulusInfo[] = (
  [
    ["up", 7],
    ["right", 8],
    ["down", 9],
    ["left", 12],
  ] as const
).flatMap(([direction, freq_hz], cls) => [
  { index: 2 * cls, cls, direction, freq_hz, luminance: 255 },
  { index: 2 * cls + 1, cls, direction, freq_hz, luminance: 180 },
]);
export const DEFAULT_BOARD: Board = { x_min_m: -0.71, x_max_m: -0.24, y_min_m: -0.4015, y_max_m: 0.4015, surface_z_m: 0 };
export const WORKSPACE_W = 1060;
export const WORKSPACE_H = 620;
