"""`reach export --bids`: a store made by a real `reach serve` (a fast virtual calibration for
subject "S-01", an EDF and a .mat uploaded for subject "P2"), stopped, then exported as a
BIDS-EEG folder. Every file path passes Debian's python3-bids-validator (is_bids); MNE reads the
EDF of the calibration with its markers at the samples of the kept recording; the sidecars say
what the files hold; the .mat is skipped with a line on stderr; --subject exports one subject.
With --postgresql the store is a database on the PostgreSQL server of the tests' fixture
(tests/support/pg_test_server.sh, its state file in REACH_TEST_PG_STATE), and the export finds
the recording files through --var.

usage: export_bids.py REACH [--postgresql]"""
import csv
import json
import os
import subprocess
import sys
import warnings

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "service"))
from reach_service import Server, check, fresh_postgresql_database, run, scratch_dir  # noqa: E402

warnings.simplefilter("ignore")
import mne  # noqa: E402
from bids_validator import BIDSValidator  # noqa: E402

mne.set_log_level("ERROR")


def tsv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f, delimiter="\t"))


def bids_paths(root):
    out = []
    for d, _, files in os.walk(root):
        for f in files:
            out.append("/" + os.path.relpath(os.path.join(d, f), root).replace(os.sep, "/"))
    return sorted(out)


def main(reach):
    if "--postgresql" not in sys.argv[2:]:
        with scratch_dir("reach-export-bids-") as tmp, Server(reach) as srv:
            export(reach, srv, tmp, ["--db", srv.db])
        return
    url = fresh_postgresql_database("reach_export")
    with scratch_dir("reach-export-bids-") as tmp:
        srv = Server(reach, var_dir=os.path.join(tmp, "var"), extra_args=["--var", os.path.join(tmp, "var")])
        os.makedirs(srv.var)
        srv.db = url
        with srv:
            export(reach, srv, tmp, ["--db", url, "--var", srv.var])
        # Without --var the files are looked for under ./var, as reach serve keeps them by default.
        elsewhere = os.path.join(tmp, "elsewhere")
        os.makedirs(elsewhere)
        r = subprocess.run([reach, "export", "--bids", os.path.join(tmp, "no-var"), "--db", url],
                           capture_output=True, text=True, cwd=elsewhere)
        check(r.returncode != 0 and "calibration-" in r.stderr, "export without --var: %d %r" % (
            r.returncode, r.stderr))


def export(reach, srv, tmp, store):
    tok = srv.admin
    s1 = srv.create_subject(tok, "S-01")["id"]
    s2 = srv.create_subject(tok, "P2")["id"]
    done = srv.calibrate(tok, s1, 4)
    kept = os.path.join(srv.var, "recordings", "calibration-%d.json" % done["id"])
    check(os.path.exists(kept), "no kept recording at %s" % kept)
    # An EDF upload for P2 (written by reach export itself), and a .mat the export skips.
    up_edf = os.path.join(tmp, "upload.edf")
    r = subprocess.run([reach, "export", "--recording", kept, "--format", "edf", "--out", up_edf],
                       capture_output=True, text=True)
    check(r.returncode == 0, "reach export --recording: %s" % r.stderr)
    with open(up_edf, "rb") as f:
        srv.call("POST", "/api/v1/subjects/%d/recordings" % s2, tok, raw=f.read(),
                 headers={"Content-Type": "application/octet-stream"}, params={"format": "edf", "name": "u.edf"},
                 expect=201)
    srv.call("POST", "/api/v1/subjects/%d/recordings" % s2, tok, raw=b"MATLAB 5.0 MAT-file" + b"\0" * 200,
             headers={"Content-Type": "application/octet-stream"}, params={"format": "mat"}, expect=201)
    check(srv.stop() == 0, "reach serve did not stop cleanly")

    root = os.path.join(tmp, "bids")
    r = subprocess.run([reach, "export", "--bids", root] + store, capture_output=True, text=True)
    print(r.stdout.strip())
    check(r.returncode == 0, "reach export --bids exited %d: %s" % (r.returncode, r.stderr))
    check("skipped recording" in r.stderr and ".mat" in r.stderr, "no skip line for the .mat: %r" % r.stderr)
    paths = bids_paths(root)
    v = BIDSValidator()
    bad = [p for p in paths if not v.is_bids(p)]
    check(not bad, "not BIDS: %s" % bad)
    cal_base = "/sub-S01/eeg/sub-S01_task-calibration_run-1"
    up_base = "/sub-P2/eeg/sub-P2_task-reaching_run-1"
    want = ["/dataset_description.json", "/participants.tsv"] + [
        b + s for b in (cal_base, up_base) for s in ("_channels.tsv", "_eeg.edf", "_eeg.json", "_events.tsv")]
    check(paths == sorted(want), "files %s, expected %s" % (paths, sorted(want)))
    print("is_bids: %d files, all valid" % len(paths))

    desc = json.load(open(os.path.join(root, "dataset_description.json")))
    check(desc["BIDSVersion"] == "1.8.0" and desc["DatasetType"] == "raw" and desc["GeneratedBy"][0]["Name"] == "reach",
          "dataset_description %s" % desc)
    check([row for row in tsv(os.path.join(root, "participants.tsv"))] ==
          [{"participant_id": "sub-S01"}, {"participant_id": "sub-P2"}], "participants.tsv")

    # The calibration: MNE reads the EDF with the kept recording's rate, names and markers.
    meta = json.load(open(kept))
    srate = meta["srate_hz"]
    x = np.fromfile(os.path.join(os.path.dirname(kept), meta["samples_file"]), dtype="<f4").reshape(-1, len(meta["channel_names"])).T
    raw = mne.io.read_raw_edf(root + cal_base + "_eeg.edf", preload=True)
    check(raw.info["sfreq"] == srate and raw.ch_names == meta["channel_names"],
          "MNE: %s Hz %s" % (raw.info["sfreq"], raw.ch_names))
    n = meta["n_samples"]
    d = raw.get_data()[:, :n] / 1e-6
    worst = np.abs(d - x).max()
    bound = max(np.abs(x[k]).max() for k in range(x.shape[0])) * 1.00001 / 32767 / 2
    check(worst <= bound, "MNE samples off by %.3g µV (half a step <= %.3g)" % (worst, bound))
    events = sorted((e["sample"], e["label"] or str(e["code"])) for e in meta["events"])
    got = sorted((int(round(a["onset"] * srate)), a["description"]) for a in raw.annotations)
    check(got == events, "MNE markers differ from the recording's: %s ... vs %s ..." % (got[:5], events[:5]))
    ev_tsv = tsv(root + cal_base + "_events.tsv")
    check(sorted((int(row["sample"]), row["trial_type"]) for row in ev_tsv) == events, "events.tsv markers")
    check(all(abs(float(row["onset"]) * srate - int(row["sample"])) < 1e-6 for row in ev_tsv), "events.tsv onsets")
    check(all(str(e["code"]) in {row["value"] for row in ev_tsv} for e in meta["events"]), "events.tsv values")
    ch = tsv(root + cal_base + "_channels.tsv")
    check([row["name"] for row in ch] == meta["channel_names"] and all(row["type"] == "EEG" and row["units"] == "\u00b5V"
                                                                      for row in ch), "channels.tsv %s" % ch)
    side = json.load(open(root + cal_base + "_eeg.json"))
    for key in ("TaskName", "SamplingFrequency", "EEGReference", "PowerLineFrequency", "SoftwareFilters",
                "RecordingDuration", "EEGChannelCount"):
        check(key in side, "_eeg.json lacks %s" % key)
    check(side["SamplingFrequency"] == srate and side["PowerLineFrequency"] == 50 and
          side["EEGChannelCount"] == len(meta["channel_names"]) and side["TaskName"] == "calibration" and
          abs(side["RecordingDuration"] - raw.n_times / srate) < 1e-9, "_eeg.json %s" % side)
    print("%s: %s Hz, %d channels, %d markers at their samples, max error %.3g µV (half a step %.3g)"
          % (cal_base + "_eeg.edf", raw.info["sfreq"], len(raw.ch_names), len(got), worst, bound))
    # The EDF upload went through read_biosig; its markers are the same labels.
    raw2 = mne.io.read_raw_edf(root + up_base + "_eeg.edf", preload=True)
    got2 = sorted((int(round(a["onset"] * srate)), a["description"]) for a in raw2.annotations)
    check(got2 == events, "the re-exported upload's markers differ")

    # --subject: that subject only.
    one = os.path.join(tmp, "bids-p2")
    r = subprocess.run([reach, "export", "--bids", one] + store + ["--subject", "P2", "--format", "bdf"],
                       capture_output=True, text=True)
    check(r.returncode == 0 and bids_paths(one) == sorted(["/dataset_description.json", "/participants.tsv"] + [
        up_base + s for s in ("_channels.tsv", "_eeg.bdf", "_eeg.json", "_events.tsv")]),
        "--subject P2 --format bdf: %s %s" % (r.stderr, bids_paths(one)))
    r = subprocess.run([reach, "export", "--bids", one] + store + ["--subject", "nobody"], capture_output=True, text=True)
    check(r.returncode == 2 and "--subject" in r.stderr, "an unknown --subject: %d %r" % (r.returncode, r.stderr))


if __name__ == "__main__":
    run(main)
