"""Every calibration and every session keeps its EEG, with markers, written as it runs:
(a) a fast calibration and a fast session both have a recording_id; the session's recording
    holds the samples it decoded and the markers of what it did (start, trials, every decision,
    the end, the virtual subject's gaze); GET /recordings/{id}/data exports it and MNE reads it;
(b) a realtime session killed by SIGKILL leaves a recording that is readable after the restart,
    up to the crash;
(c) retention: DELETE /recordings/{id} (admin only; refused while a live session writes it), and
    the cap on disk use: a new calibration or session refuses to start rather than run unrecorded."""
import json
import os
import signal
import subprocess
import tempfile
import time

from reach_service import Server, check, run, wait_for

CODES = {"running": 0x3000, "ended": 0x3003, "trial": 0x3010, "hit": 0x3011, "decision": 0x3020, "gaze": 0x1000,
         "cue": 0x2000, "flicker": 0x2100, "rest": 0x2200}


def recording_json(srv, name):
    with open(os.path.join(srv.var, "recordings", name + ".json")) as f:
        return json.load(f)


def mne_read(data, what, fmt="gdf"):
    """MNE reads the export: (sampling rate, channel names, samples, annotation descriptions)."""
    path = tempfile.mktemp(suffix="." + fmt)
    with open(path, "wb") as f:
        f.write(data)
    code = ("import mne, json, sys; mne.set_log_level('error'); r = mne.io.read_raw_%s(sys.argv[1], preload=True); " % fmt +
            "print(json.dumps([float(r.info['sfreq']), r.ch_names, int(r.n_times), [str(a['description']) for a in r.annotations]]))")
    p = subprocess.run(["/usr/bin/python3", "-c", code, path], capture_output=True, text=True)
    os.remove(path)
    check(p.returncode == 0, "MNE cannot read the %s export: %s" % (what, p.stderr[-800:]))
    return json.loads(p.stdout)


def fast_calibration_and_session(srv, tok):
    sid = srv.create_subject(tok, "KEEP1")["id"]
    c = srv.wait_calibration(tok, srv.start_calibration(tok, sid, 2)["id"])
    check(c["status"] == "done" and c["recording_id"], "calibration %s" % c)
    crec = recording_json(srv, "calibration-%d" % c["id"])
    ccodes = [e["code"] for e in crec["events"]]
    for k in ("cue", "flicker"):
        check(sum(CODES[k] <= x < CODES[k] + 8 for x in ccodes) == 32, "calibration: %d %s markers" % (
            sum(CODES[k] <= x < CODES[k] + 8 for x in ccodes), k))
    check(ccodes.count(CODES["rest"]) == 4, "calibration: %d rest markers" % ccodes.count(CODES["rest"]))
    check(crec["status"] == "complete" and "protocol" in crec and len(crec["trials"]) == 32, "calibration recording %s" % {
        k: crec[k] for k in ("status", "n_samples")})

    s = srv.call("POST", "/api/v1/sessions", tok, {"subject_id": sid, "method": "proposed", "task": "single", "n_trials": 2,
                                                  "source": {"kind": "virtual"}, "pace": "fast", "autostart": True},
                 expect=201, schema="schemas/session.json").json()
    check(s["recording_id"] is not None, "the session has no recording: %s" % s)
    fin = srv.wait_session_end(tok, s["id"])
    check(fin["state"] == "finished" and fin["recording_id"] == s["recording_id"], "session %s" % fin)
    rec = srv.call("GET", "/api/v1/recordings/%d" % s["recording_id"], tok, expect=200, schema="schemas/recording.json").json()
    check(rec["origin"] == "session" and rec["n_channels"] == 9 and rec["srate_hz"] == 512 and rec["n_samples"] > 512,
          "session recording row %s" % rec)
    check(rec["meta"]["status"] == "complete" and rec["meta"]["session_id"] == s["id"], "meta %s" % rec["meta"])
    check(rec["bytes"] == rec["n_samples"] * 9 * 4 and rec["sha256"] != "0" * 64, "totals %s" % rec)
    meta = recording_json(srv, "session-%d" % s["id"])
    check(meta["status"] == "complete" and meta["n_samples"] == rec["n_samples"], "JSON %s" % {k: meta[k] for k in ("status", "n_samples")})
    codes = [e["code"] for e in meta["events"]]
    steps = sum(len(srv.call("GET", "/api/v1/trials/%d" % t["id"], tok).json()["steps"])
                for t in srv.call("GET", "/api/v1/trials", tok, params={"session_id": s["id"]}).json()["items"])
    decisions = sum(CODES["decision"] <= x < CODES["decision"] + 4 for x in codes) + codes.count(0x3030)
    check(decisions == steps, "%d decision markers for %d stored steps" % (decisions, steps))
    check(codes.count(CODES["trial"]) >= 2 and codes.count(CODES["running"]) == 1 and codes.count(CODES["ended"]) == 1,
          "session markers %s" % sorted(set(codes)))
    check(any(CODES["gaze"] <= x < CODES["gaze"] + 8 for x in codes), "no gaze ground truth in the session's recording")
    samples = [e["sample"] for e in meta["events"]]
    check(samples == sorted(samples) and samples[-1] <= meta["n_samples"], "markers out of order or past the end")
    print("session %d: %d samples, %d markers (%d decisions = its steps)" % (s["id"], meta["n_samples"], len(codes), decisions))

    for rid, what, min_markers in ((c["recording_id"], "calibration", 68), (s["recording_id"], "session", decisions)):
        for fmt in ("gdf", "edf"):
            data = srv.call("GET", "/api/v1/recordings/%d/data" % rid, tok, params={"format": fmt}, expect=200).content
            sfreq, names, n, descriptions = mne_read(data, what, fmt)
            check(sfreq == 512 and len(names) == 9 and n > 512, "MNE read the %s %s as %s Hz, %d channels" % (
                what, fmt, sfreq, len(names)))
            check(len(descriptions) >= min_markers, "MNE read %d markers of the %s %s, expected at least %d" % (
                len(descriptions), what, fmt, min_markers))
            if fmt == "edf" and what == "calibration":
                check(sum(d.startswith("flicker:") for d in descriptions) == 32 and descriptions.count("rest") == 4,
                      "the EDF+ annotations lack the protocol's flicker onsets or rests")
            print("MNE: %s as %s at %g Hz, %d channels, %d samples, %d annotations" % (
                what, fmt.upper(), sfreq, len(names), n, len(descriptions)))
    return sid, s["recording_id"]


def killed_session(reach):
    with Server(reach) as srv:
        tok = srv.admin
        sid = srv.create_subject(tok, "KILL1")["id"]
        srv.wait_calibration(tok, srv.start_calibration(tok, sid, 1)["id"])
        s = srv.call("POST", "/api/v1/sessions", tok, {"subject_id": sid, "method": "dv", "task": "single",
                                                      "source": {"kind": "virtual"}, "pace": "realtime", "autostart": True},
                     expect=201).json()
        wait_for(lambda: srv.session(tok, s["id"])["counts"]["steps"] >= 6, 30, "6 steps")
        time.sleep(0.5)
        check(srv.kill() == -signal.SIGKILL, "SIGKILL")
        before = recording_json(srv, "session-%d" % s["id"])
        check(before["status"] == "recording", "the killed session's recording says %s" % before["status"])
        f32 = os.path.getsize(os.path.join(srv.var, "recordings", "session-%d.f32" % s["id"]))
        srv.start()  # the same database and recordings
        rec = srv.call("GET", "/api/v1/recordings/%d" % s["recording_id"], tok, expect=200).json()
        check(rec["meta"]["status"] == "complete" and rec["meta"].get("recovered") is True, "after restart %s" % rec["meta"])
        secs = rec["n_samples"] / 512.0
        check(rec["n_samples"] * 9 * 4 <= f32 and secs >= 3.0, "recovered %d samples (%.1f s) of a %d-byte file" % (
            rec["n_samples"], secs, f32))
        meta = recording_json(srv, "session-%d" % s["id"])
        decisions = sum(0x3020 <= e["code"] < 0x3024 for e in meta["events"])
        check(decisions >= 5, "recovered %d decision markers" % decisions)
        data = srv.call("GET", "/api/v1/recordings/%d/data" % s["recording_id"], tok, params={"format": "gdf"},
                        expect=200).content
        sfreq, names, n, descriptions = mne_read(data, "recovered session")
        check(n == rec["n_samples"] and len(descriptions) >= decisions, "MNE: %d samples, %d markers" % (n, len(descriptions)))
        print("SIGKILL after %d steps: %.1f s and %d decisions recovered, readable by MNE" % (decisions, secs, decisions))
        check(srv.stop() == 0, "exit code")


def retention(srv, tok, sid, rec_id):
    op = srv.token(tok, "operator", "ret")
    srv.call("DELETE", "/api/v1/recordings/%d" % rec_id, op, expect=403)
    # A running session's own recording cannot go.
    rt = srv.call("POST", "/api/v1/sessions", tok, {"subject_id": sid, "method": "dv", "task": "single",
                                                   "source": {"kind": "virtual"}, "pace": "realtime", "autostart": True},
                  expect=201).json()
    e = srv.call("DELETE", "/api/v1/recordings/%d" % rt["recording_id"], tok, expect=409).json()["error"]
    check(e["code"] == "recording.in_use", "in use: %s" % e)
    srv.call("POST", "/api/v1/sessions/%d/stop" % rt["id"], tok, expect=200)
    files = [f for f in os.listdir(os.path.join(srv.var, "recordings")) if f.startswith("session-%d." % rt["id"])]
    check(len(files) == 3, "files %s" % files)
    srv.call("DELETE", "/api/v1/recordings/%d" % rt["recording_id"], tok, expect=204)
    srv.call("GET", "/api/v1/recordings/%d" % rt["recording_id"], tok, expect=404)
    check([f for f in os.listdir(os.path.join(srv.var, "recordings")) if f.startswith("session-%d." % rt["id"])] == [],
          "the deleted recording's files remain")
    check(srv.call("GET", "/api/v1/sessions/%d" % rt["id"], tok).json()["recording_id"] is None, "the session still links it")
    srv.call("DELETE", "/api/v1/recordings/%d" % rt["recording_id"], tok, expect=404)
    print("retention: DELETE /recordings (admin), 409 while in use, files removed, link cleared")


def disk_cap(reach):
    with Server(reach, extra_args=["--max-recordings-gib", "0.004"]) as srv:  # about 4 MiB: one calibration
        tok = srv.admin
        sid = srv.create_subject(tok, "CAP1")["id"]
        srv.wait_calibration(tok, srv.start_calibration(tok, sid, 1)["id"])
        e = srv.call("POST", "/api/v1/sessions", tok, {"subject_id": sid, "method": "dv", "task": "single",
                                                      "source": {"kind": "virtual"}, "pace": "fast"}, expect=507).json()["error"]
        check(e["code"] == "recordings.full" and "max_recordings_gib" in e["message"], "cap: %s" % e)
        srv.start_calibration(tok, sid, 1, expect=507)
        check(srv.stop() == 0, "exit code")
    print("cap: at max_recordings_gib sessions and calibrations refuse to start (507 recordings.full)")


def main(reach):
    with Server(reach) as srv:
        sid, _ = fast_calibration_and_session(srv, srv.admin)
        retention(srv, srv.admin, sid, 1)
        check(srv.stop() == 0, "exit code")
    killed_session(reach)
    disk_cap(reach)


if __name__ == "__main__":
    run(main)
