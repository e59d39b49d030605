-- Several servers on one database: each server's row, with the heartbeat it writes every
-- couple of seconds; the server that runs each session, calibration and experiment, and the
-- server whose var directory holds each recording's files. The owner stays after the row has
-- ended (which station ran it); it is no foreign key, since a server's row goes when it is
-- declared dead or stops.
CREATE TABLE servers (
  id            TEXT PRIMARY KEY NOT NULL,
  public_url    TEXT NOT NULL,
  started_utc   TEXT NOT NULL,
  heartbeat_utc TEXT NOT NULL
);
ALTER TABLE sessions ADD COLUMN owner TEXT;
ALTER TABLE calibrations ADD COLUMN owner TEXT;
ALTER TABLE experiments ADD COLUMN owner TEXT;
ALTER TABLE recordings ADD COLUMN owner TEXT;
CREATE INDEX sessions_by_owner ON sessions(owner, state);
