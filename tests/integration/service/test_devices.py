"""Amplifiers in the service, through the real libeegdev path with its datafile plugin (no
amplifier here): GET /devices; a device a server does not allow is 403 naming the plugin; with
--allowed-devices datafile a realtime session replays a calibration exported as GDF and decodes
steps from it; a device that cannot be opened is 422 naming it and eegdev's reason, and nothing
starts; when the file ends the samples stop and the session stops the arm and says so."""
import json
import os
import subprocess
import time

from reach_service import Server, check, receive_json, run, scratch_dir, wait_for


def session_count(srv, tok):
    return len(srv.call("GET", "/api/v1/sessions", tok, params={"limit": 500}).json()["items"])


def main(reach):
    with scratch_dir("reach-devices-") as work:
        with Server(reach) as srv:
            tok = srv.admin
            sup = srv.token(tok, "supervisor", "s")
            d = srv.call("GET", "/api/v1/devices", tok, expect=200, schema="schemas/devices.json").json()
            names = {p["name"]: p["allowed"] for p in d["plugins"]}
            check(d["available"] and "datafile" in names and not any(names.values()) and d["allowed_devices"] == [],
                  "devices without allowed_devices: %s" % d)
            srv.call("GET", "/api/v1/devices", sup, expect=403)
            sid = srv.create_subject(tok, "DEV0")["id"]
            srv.wait_calibration(tok, srv.start_calibration(tok, sid, 1)["id"])
            n0 = session_count(srv, tok)
            e = srv.call("POST", "/api/v1/sessions", tok, {"subject_id": sid, "method": "dv", "task": "single",
                                                          "source": {"kind": "device", "device": "datafile|path|/x.gdf"},
                                                          "pace": "realtime"}, expect=403).json()["error"]
            check(e["code"] == "device.not_allowed" and e["field"] == "source.device" and "datafile" in e["message"],
                  "not allowed: %s" % e)
            check(session_count(srv, tok) == n0, "a refused device session was stored")
            check(srv.stop() == 0, "exit code")

        with Server(reach, extra_args=["--allowed-devices", "datafile"]) as srv:
            tok = srv.admin
            d = srv.call("GET", "/api/v1/devices", tok, expect=200, schema="schemas/devices.json").json()
            check({p["name"]: p["allowed"] for p in d["plugins"]}.get("datafile") is True, "datafile not allowed: %s" % d)
            sid = srv.create_subject(tok, "DEV1")["id"]
            c = srv.wait_calibration(tok, srv.start_calibration(tok, sid, 1)["id"])
            gdf = os.path.join(work, "calibration-export.gdf")  # a '-' in the name: eegdev's parser refuses it
            with open(gdf, "wb") as f:
                f.write(srv.call("GET", "/api/v1/recordings/%d/data" % c["recording_id"], tok, params={"format": "gdf"},
                                 expect=200).content)
            body = {"subject_id": sid, "method": "dv", "task": "single", "n_trials": 1, "pace": "realtime",
                    "source": {"kind": "device", "device": "datafile|path|" + gdf}}
            # Refusals first: nothing starts.
            n0 = session_count(srv, tok)
            e = srv.call("POST", "/api/v1/sessions", tok, dict(body, source={"kind": "device", "device": "datafile|path|/nonexistent/a.gdf"}),
                         expect=422).json()["error"]
            check(e["code"] == "source.open_failed" and "/nonexistent/a.gdf" in e["message"], "bad file: %s" % e)
            e = srv.call("POST", "/api/v1/sessions", tok, dict(body, source={"kind": "device", "device": "biosemi"}),
                         expect=403).json()["error"]
            check(e["code"] == "device.not_allowed" and "biosemi" in e["message"], "biosemi: %s" % e)
            srv.call("POST", "/api/v1/sessions", tok, dict(body, pace="fast"), expect=422)
            e = srv.call("POST", "/api/v1/sessions", tok, dict(body, source={"kind": "device", "device": "datafile|path|" + gdf,
                                                                            "channels": ["Oz", "Iz"]}), expect=422).json()["error"]
            check("Iz" in e["message"], "a channel the device lacks: %s" % e)
            check(session_count(srv, tok) == n0, "refused device sessions were stored")
            # Calibrations take the same device sources, refused the same way before anything runs.
            cal_path = "/api/v1/subjects/%d/calibrations" % sid
            n_cal = len(srv.call("GET", cal_path, tok).json()["items"])
            e = srv.call("POST", cal_path, tok, {"source": {"kind": "device", "device": "tobiia"}}, expect=403).json()["error"]
            check(e["code"] == "device.not_allowed", "calibration on tobiia: %s" % e)
            e = srv.call("POST", cal_path, tok, {"source": {"kind": "device", "device": "datafile|path|/nonexistent/b.gdf"}},
                         expect=422).json()["error"]
            check(e["code"] == "source.open_failed" and "/nonexistent/b.gdf" in e["message"], "calibration on a missing file: %s" % e)
            srv.call("POST", cal_path, tok, {"source": {"kind": "device", "device": "datafile|path|" + gdf}, "pace": "fast"}, expect=422)
            check(len(srv.call("GET", cal_path, tok).json()["items"]) == n_cal, "refused device calibrations were stored")

            # The calibration, replayed by the amplifier path in real time, decodes steps.
            s = srv.call("POST", "/api/v1/sessions", tok, dict(body, autostart=True), expect=201, schema="schemas/session.json").json()
            check(s["config"]["source"]["device"] == "datafile|path|" + gdf, "source echo %s" % s["config"]["source"])
            wait_for(lambda: srv.call("GET", "/api/v1/sessions/%d" % s["id"], tok).json()["counts"]["steps"] >= 6, 30,
                     "6 decoded steps from the device")
            got = srv.call("GET", "/api/v1/sessions/%d" % s["id"], tok).json()
            srv.call("POST", "/api/v1/sessions/%d/stop" % s["id"], tok, expect=200)
            print("device session: %d steps decoded from %s in real time" % (got["counts"]["steps"], os.path.basename(gdf)))

            # A short file: when it ends, the samples stop; the session stops the arm and says so.
            # 6 s of the calibration's recording, cut in its own layout and written as GDF by
            # `reach export`.
            seconds = 6.0
            kept = os.path.join(srv.var, "recordings", "calibration-%d" % c["id"])
            with open(kept + ".json") as f:
                meta = json.load(f)
            n = int(seconds * 512)
            meta["n_samples"] = n
            meta["events"] = [e for e in meta["events"] if e["sample"] < n]
            meta["samples_file"] = "cut.f32"
            with open(os.path.join(work, "cut.json"), "w") as f:
                json.dump(meta, f)
            with open(kept + ".f32", "rb") as src, open(os.path.join(work, "cut.f32"), "wb") as dst:
                dst.write(src.read(n * 9 * 4))
            short_gdf = os.path.join(work, "short.gdf")
            subprocess.run([reach, "export", "--recording", os.path.join(work, "cut.json"), "--format", "gdf", "--out", short_gdf],
                           check=True)
            s2 = srv.call("POST", "/api/v1/sessions", tok, dict(body, n_trials=3, source={"kind": "device", "device": "datafile|path|" + short_gdf}),
                          expect=201).json()
            ws = srv.ws(s2["ws"], tok)
            receive_json(ws)
            ws.send(json.dumps({"type": "control", "action": "start"}))
            t0 = time.time()
            alerts, state = [], None
            while time.time() - t0 < seconds + 20 and state not in ("failed", "paused", "stopped", "finished"):
                m = receive_json(ws, timeout_s=seconds + 20)
                if m["type"] == "alert":
                    alerts.append(m["kind"])
                if m["type"] == "session" and m["state"] != "running":
                    state = m["state"]
            ws.close()
            took = time.time() - t0
            check(state == "failed" and "eeg.ended" in alerts and took < seconds + 10,
                  "the %.1f s file ended: state %s after %.1f s, alerts %s" % (seconds, state, took, alerts))
            got = srv.call("GET", "/api/v1/sessions/%d" % s2["id"], tok).json()
            print("the %.1f s file ended: session %s after %.1f s with alerts %s (%s)" % (
                seconds, state, took, sorted(set(alerts)), got["error"]))
            check(got["error"]["message"].find("ended") >= 0, "the stored error: %s" % got["error"])
            check(srv.stop() == 0, "exit code")


if __name__ == "__main__":
    run(main)
