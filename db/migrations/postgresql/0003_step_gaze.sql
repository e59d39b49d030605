-- Where a virtual subject looked during each step's decoding window (its ground truth; -1 for
-- the other sources and for steps stored before it was kept), and how often the gaze changed
-- in that window. The class column takes the name it has on the wire and in every CSV.
ALTER TABLE steps RENAME COLUMN cls TO class;
ALTER TABLE steps ADD COLUMN gaze INTEGER NOT NULL DEFAULT -1 CHECK (gaze BETWEEN -1 AND 7);
ALTER TABLE steps ADD COLUMN gaze_changes INTEGER NOT NULL DEFAULT 0 CHECK (gaze_changes >= 0);
