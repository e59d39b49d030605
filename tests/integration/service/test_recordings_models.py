"""Recordings (a real GDF from the shared data set uploaded and read back, bad uploads
refused), calibration from a stored recording (a second model version), model activation, a
session replaying a recording, and pause/resume over REST."""
import hashlib
import os
import sys
import time

from reach_service import Server, check, run

GDF = "ssvep-exo-kalunga2016/original/sub-01_2012-07-06_19-02-16.gdf"


def data_file():
    root = os.environ.get("REACH_DATA_DIR") or os.path.join(os.path.dirname(__file__), "..", "..", "..", "..", "shared", "data")
    path = os.path.abspath(os.path.join(root, GDF))
    if not os.path.exists(path):
        print("FAIL: the real-EEG data set is missing: %s not found. Set REACH_DATA_DIR to the folder that "
              "holds ssvep-exo-kalunga2016/." % path)
        sys.exit(1)
    return path


def main(reach):
    gdf = data_file()
    with Server(reach, extra_args=["--max-upload-mib", "8"]) as srv:
        tok = srv.admin
        sid = srv.create_subject(tok, "REC1")["id"]
        raw = open(gdf, "rb").read()
        up = srv.call("POST", "/api/v1/subjects/%d/recordings" % sid, tok, raw=raw,
                      headers={"Content-Type": "application/octet-stream"}, params={"format": "gdf", "name": "sub-01.gdf"},
                      expect=201, schema="schemas/recording.json").json()
        check(up["sha256"] == hashlib.sha256(raw).hexdigest(), "stored checksum differs from the file's")
        check(up["bytes"] == len(raw) and up["origin"] == "upload" and up["format"] == "gdf", "upload %s" % up)
        check(up["srate_hz"] == 256 and up["n_channels"] == 8 and up["n_samples"] == 57024, "GDF header read as %s" % up)
        print("upload: %d bytes of GDF, %g Hz, %d channels, %d samples" % (up["bytes"], up["srate_hz"], up["n_channels"], up["n_samples"]))
        # Bad uploads: not GDF, wrong media type, over the limit, unknown format.
        r = srv.call("POST", "/api/v1/subjects/%d/recordings" % sid, tok, raw=b"\x00" * 4096,
                     headers={"Content-Type": "application/octet-stream"}, params={"format": "gdf"}, expect=422)
        check(r.json()["error"]["code"].startswith("data."), "garbage GDF: %s" % r.text)
        srv.call("POST", "/api/v1/subjects/%d/recordings" % sid, tok, raw=raw, headers={"Content-Type": "text/plain"},
                 params={"format": "gdf"}, expect=415)
        srv.call("POST", "/api/v1/subjects/%d/recordings" % sid, tok, raw=b"\x00" * (9 << 20),
                 headers={"Content-Type": "application/octet-stream"}, params={"format": "gdf"}, expect=413)
        srv.call("POST", "/api/v1/subjects/%d/recordings" % sid, tok, raw=raw,
                 headers={"Content-Type": "application/octet-stream"}, params={"format": "wav"}, expect=400)
        listed = srv.call("GET", "/api/v1/subjects/%d/recordings" % sid, tok, expect=200).json()["items"]
        check([x["id"] for x in listed] == [up["id"]], "refused uploads left recordings: %s" % listed)
        leftovers = os.listdir(os.path.join(srv.var, "uploads"))
        check(leftovers == [], "refused uploads left files: %s" % leftovers)
        # An uploaded GDF trains only when the request maps its markers to the protocol: 422
        # naming "events" without them. This one is the data set's 3-class protocol, so no
        # mapping makes it the calibration protocol of 8 stimuli: 422 naming what is missing.
        r = srv.call("POST", "/api/v1/subjects/%d/calibrations" % sid, tok,
                     {"source": {"kind": "recording", "recording_id": up["id"]}}, expect=422).json()["error"]
        check(r["code"] == "data.markers" and r["field"] == "events", "GDF without events: %s" % r)
        r = srv.call("POST", "/api/v1/subjects/%d/calibrations" % sid, tok,
                     {"source": {"kind": "recording", "recording_id": up["id"]},
                      "events": {"cue": 32779, "flicker": [33024, 33025, 33026, 33027, 33028, 33029, 33030, 33031]}},
                     expect=422).json()["error"]
        check(r["code"] == "data.markers" and r["field"] == "events.flicker.4", "exo GDF mapped to 8 stimuli: %s" % r)

        # Calibrate on a virtual subject, then again from the recording it kept: model v2.
        c1 = srv.wait_calibration(tok, srv.start_calibration(tok, sid, 4)["id"], 60)
        cal2 = srv.call("POST", "/api/v1/subjects/%d/calibrations" % sid, tok,
                        {"source": {"kind": "recording", "recording_id": c1["recording_id"]}, "window_s": 1.0}, expect=202).json()
        c2 = srv.wait_calibration(tok, cal2["id"], 60)
        check(c2["status"] == "done" and c2["recording_id"] == c1["recording_id"], "recalibration %s" % c2)
        check(abs(c2["report"]["cca_accuracy"] - c1["report"]["cca_accuracy"]) < 1e-12,
              "the same recording trained to another accuracy: %s vs %s" % (c1["report"]["cca_accuracy"], c2["report"]["cca_accuracy"]))
        models = srv.call("GET", "/api/v1/subjects/%d/models" % sid, tok, expect=200, schema="schemas/model-list.json").json()["items"]
        check([m["version"] for m in models] == [1, 2] and models[1]["active"] and not models[0]["active"], "models %s" % models)
        m1 = srv.call("POST", "/api/v1/subjects/%d/models/%d/activate" % (sid, models[0]["id"]), tok, expect=200).json()
        check(m1["active"], "activation")
        full = srv.call("GET", "/api/v1/models/%d" % models[0]["id"], tok, expect=200, schema="schemas/model.json").json()
        check(full["model"]["format_version"] == 1, "model JSON")

        # A session that replays the calibration recording (fast), on the active model v1.
        s = srv.call("POST", "/api/v1/sessions", tok, {"subject_id": sid, "method": "dv", "task": "single", "n_trials": 1,
                                                      "source": {"kind": "recording", "recording_id": c1["recording_id"]},
                                                      "pace": "fast", "autostart": True}, expect=201).json()
        check(s["model_id"] == models[0]["id"], "the session did not take the active model")
        fin = srv.wait_session_end(tok, s["id"], running=("created", "running"), what="replay session")
        check(fin["state"] == "finished" and fin["counts"]["steps"] > 0, "replay session %s" % fin)

        # Replaying the exo GDF (8 channels at 256 Hz) with a model of the virtual subject's 9
        # channels at 512 Hz is refused when the session is created, before anything runs.
        r = srv.call("POST", "/api/v1/sessions", tok, {"subject_id": sid, "method": "dv", "task": "single", "n_trials": 1,
                                                      "source": {"kind": "recording", "recording_id": up["id"]},
                                                      "pace": "fast"}, expect=422).json()["error"]
        check(r["code"] == "calib.model_mismatch", "replay of another montage: %s" % r)

        # Pause and resume a realtime session over REST; invalid transitions are 409.
        rt = srv.call("POST", "/api/v1/sessions", tok, {"subject_id": sid, "method": "proposed", "task": "single",
                                                       "source": {"kind": "virtual"}, "pace": "realtime"}, expect=201).json()
        srv.call("POST", "/api/v1/sessions/%d/pause" % rt["id"], tok, expect=409)
        srv.call("POST", "/api/v1/sessions/%d/start" % rt["id"], tok, expect=200)
        srv.call("POST", "/api/v1/sessions/%d/start" % rt["id"], tok, expect=409)
        time.sleep(2.5)
        p = srv.call("POST", "/api/v1/sessions/%d/pause" % rt["id"], tok, expect=200).json()
        check(p["state"] == "paused", "pause gave %s" % p["state"])
        t_paused = p["counts"]["t_s"]
        time.sleep(1.0)
        check(abs(srv.session(tok, rt["id"])["counts"]["t_s"] - t_paused) < 0.05,
              "session time ran on while paused")
        r = srv.call("POST", "/api/v1/sessions/%d/resume" % rt["id"], tok, expect=200).json()
        check(r["state"] == "running", "resume gave %s" % r["state"])
        r = srv.call("POST", "/api/v1/sessions/%d/stop" % rt["id"], tok, expect=200).json()
        check(r["state"] == "stopped", "stop gave %s" % r["state"])
        srv.call("POST", "/api/v1/sessions/%d/resume" % rt["id"], tok, expect=409)
        print("recordings, recalibration, model activation, replay session, pause/resume: checked")
        check(srv.stop() == 0, "exit code")


if __name__ == "__main__":
    run(main)
