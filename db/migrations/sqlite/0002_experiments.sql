-- Experiments: the paper's study run by the server on a virtual cohort. Its subjects,
-- sessions, trials and steps are ordinary rows (sessions carry config.experiment_id); this
-- table keeps the request, the progress and the analysis summary.
CREATE TABLE experiments (
  id INTEGER PRIMARY KEY,
  status TEXT NOT NULL DEFAULT 'running' CHECK (status IN ('running', 'done', 'failed')),
  request TEXT NOT NULL DEFAULT '{}',
  progress TEXT NOT NULL DEFAULT '{}',
  summary TEXT,
  error TEXT,
  created_utc TEXT NOT NULL,
  finished_utc TEXT
);
