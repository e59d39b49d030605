-- Every session keeps its EEG: recordings of origin 'session', and each session's link to its
-- recording. SQLite cannot change a CHECK constraint in place, so the table is rebuilt with its
-- rows; the rebuild's DROP deletes the old rows first, which sets the calibrations' links to
-- NULL (ON DELETE SET NULL), so they are kept aside and put back.
CREATE TEMP TABLE calibration_recordings AS
  SELECT id, recording_id FROM calibrations WHERE recording_id IS NOT NULL;
CREATE TABLE recordings_v4 (
  id          INTEGER PRIMARY KEY,
  subject_id  INTEGER NOT NULL REFERENCES subjects(id) ON DELETE CASCADE,
  origin      TEXT NOT NULL CHECK (origin IN ('calibration', 'upload', 'session')),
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
INSERT INTO recordings_v4 (id, subject_id, origin, format, path, bytes, sha256_hex, srate_hz, n_channels, n_samples, meta, created_utc)
  SELECT id, subject_id, origin, format, path, bytes, sha256_hex, srate_hz, n_channels, n_samples, meta, created_utc FROM recordings;
DROP TABLE recordings;
ALTER TABLE recordings_v4 RENAME TO recordings;
CREATE INDEX recordings_by_subject ON recordings(subject_id, id);
UPDATE calibrations SET recording_id = (SELECT c.recording_id FROM calibration_recordings c WHERE c.id = calibrations.id)
  WHERE id IN (SELECT id FROM calibration_recordings);
DROP TABLE calibration_recordings;
ALTER TABLE sessions ADD COLUMN recording_id INTEGER REFERENCES recordings(id) ON DELETE SET NULL;
