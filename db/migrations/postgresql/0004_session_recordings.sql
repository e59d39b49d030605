-- Every session keeps its EEG: recordings of origin 'session', and each session's link to its
-- recording. PostgreSQL changes the CHECK constraint in place (SQLite rebuilds the table).
ALTER TABLE recordings DROP CONSTRAINT recordings_origin_check;
ALTER TABLE recordings ADD CONSTRAINT recordings_origin_check
  CHECK (origin IN ('calibration', 'upload', 'session'));
ALTER TABLE sessions ADD COLUMN recording_id BIGINT REFERENCES recordings(id) ON DELETE SET NULL;
