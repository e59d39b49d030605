-- 0001: the first schema. Times are ISO-8601 UTC text; JSON columns are text.
-- Everything that belongs to a subject goes with it (ON DELETE CASCADE from subjects down).

CREATE TABLE subjects (
  id          INTEGER PRIMARY KEY,
  code        TEXT NOT NULL UNIQUE,
  notes       TEXT NOT NULL DEFAULT '',
  created_utc TEXT NOT NULL,
  updated_utc TEXT NOT NULL
);

-- API tokens: only SHA-256(salt || secret) is kept, never the secret.
CREATE TABLE tokens (
  id          INTEGER PRIMARY KEY,
  role        TEXT NOT NULL CHECK (role IN ('admin', 'operator', 'supervisor')),
  label       TEXT NOT NULL DEFAULT '',
  salt_hex    TEXT NOT NULL,
  hash_hex    TEXT NOT NULL UNIQUE,
  created_utc TEXT NOT NULL,
  revoked_utc TEXT
);

CREATE TABLE recordings (
  id          INTEGER PRIMARY KEY,
  subject_id  INTEGER NOT NULL REFERENCES subjects(id) ON DELETE CASCADE,
  origin      TEXT NOT NULL CHECK (origin IN ('calibration', 'upload')),
  format      TEXT NOT NULL,
  path        TEXT NOT NULL,
  bytes       INTEGER NOT NULL,
  sha256_hex  TEXT NOT NULL,
  srate_hz    REAL NOT NULL,
  n_channels  INTEGER NOT NULL,
  n_samples   INTEGER NOT NULL,
  meta        TEXT NOT NULL DEFAULT '{}',
  created_utc TEXT NOT NULL
);
CREATE INDEX recordings_by_subject ON recordings(subject_id, id);

-- calibrations.model_id and models.calibration_id point at each other; SET NULL keeps the
-- survivor when one side is removed on its own.
CREATE TABLE calibrations (
  id           INTEGER PRIMARY KEY,
  subject_id   INTEGER NOT NULL REFERENCES subjects(id) ON DELETE CASCADE,
  status       TEXT NOT NULL CHECK (status IN ('running', 'done', 'failed')),
  request      TEXT NOT NULL DEFAULT '{}',
  progress     TEXT NOT NULL DEFAULT '{}',
  report       TEXT,
  model_id     INTEGER REFERENCES models(id) ON DELETE SET NULL,
  recording_id INTEGER REFERENCES recordings(id) ON DELETE SET NULL,
  error        TEXT,
  created_utc  TEXT NOT NULL,
  finished_utc TEXT
);
CREATE INDEX calibrations_by_subject ON calibrations(subject_id, id);
CREATE INDEX calibrations_by_status ON calibrations(status);

CREATE TABLE models (
  id             INTEGER PRIMARY KEY,
  subject_id     INTEGER NOT NULL REFERENCES subjects(id) ON DELETE CASCADE,
  version        INTEGER NOT NULL CHECK (version >= 1),
  active         INTEGER NOT NULL DEFAULT 0 CHECK (active IN (0, 1)),
  calibration_id INTEGER REFERENCES calibrations(id) ON DELETE SET NULL,
  model          TEXT NOT NULL,
  created_utc    TEXT NOT NULL,
  UNIQUE (subject_id, version)
);
-- At most one active model per subject, enforced by the file itself.
CREATE UNIQUE INDEX models_one_active ON models(subject_id) WHERE active = 1;

CREATE TABLE sessions (
  id          INTEGER PRIMARY KEY,
  subject_id  INTEGER NOT NULL REFERENCES subjects(id) ON DELETE CASCADE,
  model_id    INTEGER REFERENCES models(id) ON DELETE SET NULL,
  state       TEXT NOT NULL CHECK (state IN ('created', 'running', 'paused', 'stopped',
                                             'finished', 'aborted', 'failed')),
  config      TEXT NOT NULL DEFAULT '{}',
  error       TEXT,
  created_utc TEXT NOT NULL,
  started_utc TEXT,
  ended_utc   TEXT
);
CREATE INDEX sessions_by_subject ON sessions(subject_id, id);
CREATE INDEX sessions_by_state ON sessions(state);

-- "index" is an SQL keyword, hence trial_index.
CREATE TABLE trials (
  id          INTEGER PRIMARY KEY,
  session_id  INTEGER NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
  subject_id  INTEGER NOT NULL REFERENCES subjects(id) ON DELETE CASCADE,
  method      TEXT NOT NULL CHECK (method IN ('proposed', 'dav', 'dv')),
  task        TEXT NOT NULL CHECK (task IN ('single', 'multi')),
  trial_index INTEGER NOT NULL,
  attempt     INTEGER NOT NULL DEFAULT 0,
  status      TEXT NOT NULL CHECK (status IN ('running', 'hit', 'failed', 'aborted')),
  targets     TEXT NOT NULL DEFAULT '[]',
  metrics     TEXT,
  start_t_s   REAL NOT NULL,
  end_t_s     REAL,
  created_utc TEXT NOT NULL
);
CREATE INDEX trials_by_subject ON trials(subject_id, id);
CREATE INDEX trials_by_session ON trials(session_id, id);
CREATE INDEX trials_by_method ON trials(method, id);
CREATE INDEX trials_by_task ON trials(task, id);
CREATE INDEX trials_by_status ON trials(status);

-- One row per 0.5 s decision step; the units are in the column names. rho: JSON array (4).
-- The measured columns are nullable: SQLite stores NaN as NULL (a skipped step has no alpha).
CREATE TABLE steps (
  trial_id          INTEGER NOT NULL REFERENCES trials(id) ON DELETE CASCADE,
  k                 INTEGER NOT NULL,
  t_s               REAL NOT NULL,
  cls               INTEGER NOT NULL CHECK (cls BETWEEN -1 AND 3),
  rho               TEXT NOT NULL DEFAULT '[]',
  alpha             REAL,
  d                 REAL,
  speed_px_s        REAL,
  vx_px_s           REAL,
  vy_px_s           REAL,
  cursor_x_px       REAL,
  cursor_y_px       REAL,
  target_x_px       REAL,
  target_y_px       REAL,
  tcp_x_mm          REAL,
  tcp_y_mm          REAL,
  tcp_z_mm          REAL,
  projected_x_mm    REAL,
  projected_y_mm    REAL,
  tracking_error_mm REAL,
  PRIMARY KEY (trial_id, k)
) WITHOUT ROWID;

CREATE TABLE frame_reports (
  id           INTEGER PRIMARY KEY,
  session_id   INTEGER NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
  refresh_hz   REAL NOT NULL,
  frames       INTEGER NOT NULL,
  dropped      INTEGER NOT NULL,
  intervals_ms TEXT NOT NULL DEFAULT '{}',
  created_utc  TEXT NOT NULL
);
CREATE INDEX frame_reports_by_session ON frame_reports(session_id, id);

-- session_id null: a server-wide event.
CREATE TABLE events (
  id          INTEGER PRIMARY KEY,
  session_id  INTEGER REFERENCES sessions(id) ON DELETE CASCADE,
  level       TEXT NOT NULL CHECK (level IN ('info', 'warning', 'error')),
  kind        TEXT NOT NULL,
  message     TEXT NOT NULL DEFAULT '',
  data        TEXT NOT NULL DEFAULT '{}',
  created_utc TEXT NOT NULL
);
CREATE INDEX events_by_session ON events(session_id, id);
