"""What the offline tools make reaches the service, and the server keeps its word on limits,
configuration spelling and shutdown:
(a) a model written by `reach calibrate --model-out` is imported with POST /subjects/{id}/models
    and drives a fast session to `finished`; a model the server cannot use is 422;
(b) a lab's own GDF of the calibration protocol (other event codes) trains a model once the
    request maps its markers, the same model as the server's own recording gave;
(c) --max-body-kib 2 --max-upload-mib 1: a 3 000-byte upload is not 413, a 3 000-byte JSON body is;
(d) a config file line `log-format = text` is accepted;
(e) a realtime session running when SIGTERM arrives is stored aborted with error server.shutdown."""
import json
import os
import struct
import subprocess
import time

from reach_service import Server, check, run, scratch_dir


def relabel_gdf(data, n_events, mapping):
    """The GDF 2 file with every event type in `mapping` replaced and the duration of those
    events cleared (the lab's software marks onsets only). The event table follows the data
    records; its mode byte says which arrays follow the positions and types (2: channels and
    durations, 4: time stamps)."""
    head_blocks, n_rec, ns = struct.unpack_from("<H", data, 184)[0], struct.unpack_from("<q", data, 236)[0], \
        struct.unpack_from("<H", data, 252)[0]
    size = {3: 2, 4: 2, 5: 4, 6: 4, 16: 4, 17: 8}
    spr = [struct.unpack_from("<I", data, 256 + 216 * ns + 4 * k)[0] for k in range(ns)]
    gdftyp = [struct.unpack_from("<I", data, 256 + 220 * ns + 4 * k)[0] for k in range(ns)]
    start = head_blocks * 256 + n_rec * sum(spr[k] * size[gdftyp[k]] for k in range(ns))
    mode, n = data[start], int.from_bytes(data[start + 1:start + 4], "little")
    check(mode & 2 and n == n_events, "GDF event table: mode %d with %d events, expected durations and %d events" % (mode, n, n_events))
    out = bytearray(data)
    typ = start + 8 + 4 * n
    dur = typ + 2 * n + 2 * n
    changed = 0
    for i in range(n):
        (code,) = struct.unpack_from("<H", out, typ + 2 * i)
        if code in mapping:
            struct.pack_into("<H", out, typ + 2 * i, mapping[code])
            struct.pack_into("<I", out, dur + 4 * i, 0)
            changed += 1
    return bytes(out), changed


def model_import(srv, reach, tok, work):
    sid = srv.create_subject(tok, "OFF1")["id"]
    model_file = os.path.join(work, "s3-model.json")
    subprocess.run([reach, "calibrate", "--source", "virtual", "--subject-seed", "3", "--quiet", "--model-out", model_file],
                   check=True, stdout=subprocess.DEVNULL)
    raw = open(model_file, "rb").read()
    m = srv.call("POST", "/api/v1/subjects/%d/models" % sid, tok, raw=raw, headers={"Content-Type": "application/json"},
                 expect=201, schema="schemas/model-summary.json")
    summary = m.json()
    check(summary["version"] == 1 and summary["active"] and summary["calibration_id"] is None, "imported %s" % summary)
    check(m.headers.get("Location") == "/api/v1/models/%d" % summary["id"], "Location %s" % m.headers.get("Location"))
    full = srv.call("GET", "/api/v1/models/%d" % summary["id"], tok, expect=200, schema="schemas/model.json").json()
    check(full["model"] == json.loads(raw), "the stored model differs from the file")
    s = srv.call("POST", "/api/v1/sessions", tok, {"subject_id": sid, "method": "proposed", "task": "single", "n_trials": 2,
                                                  "source": {"kind": "virtual", "subject_seed": 3}, "pace": "fast",
                                                  "autostart": True}, expect=201).json()
    check(s["model_id"] == summary["id"], "the session took model %s, not the imported one" % s["model_id"])
    fin = srv.wait_session_end(tok, s["id"], running=("created", "running"))
    check(fin["state"] == "finished" and fin["counts"]["steps"] > 0, "session on the imported model: %s" % fin)

    # Models the server cannot use, and a bad query: nothing imported.
    model = json.loads(raw)
    bad = dict(model, format_version=2)
    e = srv.call("POST", "/api/v1/subjects/%d/models" % sid, tok, bad, expect=422).json()["error"]
    check(e["code"] == "data.model_format" and "format_version 2" in e["message"], "format_version 2: %s" % e)
    bad = json.loads(raw)
    del bad["speed"]
    e = srv.call("POST", "/api/v1/subjects/%d/models" % sid, tok, bad, expect=422).json()["error"]
    check(e["code"] == "data.model_format" and "speed" in e["message"], "no speed: %s" % e)
    srv.call("POST", "/api/v1/subjects/%d/models" % sid, tok, raw=b"{not json", headers={"Content-Type": "application/json"},
             expect=400)
    srv.call("POST", "/api/v1/subjects/%d/models" % sid, tok, model, params={"activate": "maybe"}, expect=400)
    srv.call("POST", "/api/v1/subjects/999/models", tok, model, expect=404)
    # activate=false keeps the active one.
    second = srv.call("POST", "/api/v1/subjects/%d/models" % sid, tok, model, params={"activate": "false"}, expect=201).json()
    check(second["version"] == 2 and not second["active"], "second import %s" % second)
    listed = srv.call("GET", "/api/v1/subjects/%d/models" % sid, tok, expect=200).json()["items"]
    check([x["active"] for x in listed] == [True, False], "after activate=false: %s" % listed)
    print("model import: %d bytes, session %d finished with %d steps; bad models refused" % (
        len(raw), s["id"], fin["counts"]["steps"]))


def lab_recording(srv, tok):
    subject, own = srv.calibrated_subject(tok, "LAB1", 5)
    sid = subject["id"]
    rec_id = own["recording_id"]
    rec_json = json.load(open(os.path.join(srv.var, "recordings", "calibration-%d.json" % own["id"])))
    n_events = len(rec_json["events"])
    exported = srv.call("GET", "/api/v1/recordings/%d/data" % rec_id, tok, params={"format": "gdf"}, expect=200)
    check(exported.headers["Content-Type"] == "application/octet-stream" and exported.content[:6] == b"GDF 2.",
          "export: %s, %r" % (exported.headers.get("Content-Type"), exported.content[:8]))
    check(os.listdir(os.path.join(srv.var, "exports")) == [], "the export left files behind")
    # OpenViBE's codes: VisualStimulationStart for every cue, Label_0s for the flicker of stimulus s.
    mapping = {0x2000 + s: 32779 for s in range(8)}
    mapping.update({0x2100 + s: 33024 + s for s in range(8)})
    lab, changed = relabel_gdf(exported.content, n_events, mapping)
    check(changed == 64, "relabelled %d markers, expected 64 (32 cues, 32 flickers)" % changed)
    up = srv.call("POST", "/api/v1/subjects/%d/recordings" % sid, tok, raw=lab,
                  headers={"Content-Type": "application/octet-stream"}, params={"format": "gdf", "name": "lab.gdf"},
                  expect=201).json()
    check(up["n_channels"] == 9 and up["srate_hz"] == 512, "uploaded %s" % up)
    path = "/api/v1/subjects/%d/calibrations" % sid
    source = {"kind": "recording", "recording_id": up["id"]}
    e = srv.call("POST", path, tok, {"source": source, "pace": "fast"}, expect=422).json()["error"]
    check(e["code"] == "data.markers" and e["field"] == "events", "no events: %s" % e)
    flicker = {str(s): 33024 + s for s in range(8)}
    e = srv.call("POST", path, tok, {"source": source, "events": {"cue": 32779, "flicker": dict(flicker, **{"5": 40000})}},
                 expect=422).json()["error"]
    check(e["code"] == "data.markers" and e["field"] == "events.flicker.5" and "40000" in e["message"], "wrong code: %s" % e)
    e = srv.call("POST", path, tok, {"source": source, "events": {"cue": 1, "flicker": flicker}}, expect=422).json()["error"]
    check(e["field"] == "events.cue", "wrong cue: %s" % e)
    e = srv.call("POST", path, tok, {"source": source, "events": {"cue": 32779}}, expect=400).json()["error"]
    check(e["field"] == "events.flicker", "no flicker map: %s" % e)
    body = {"source": source, "events": {"cue": 32779, "flicker": flicker, "flicker_s": 7}, "pace": "fast"}
    lab_cal = srv.call("POST", path, tok, body, expect=202).json()
    done = srv.wait_calibration(tok, lab_cal["id"])
    check(done["status"] == "done", "lab calibration %s" % done)
    check(done["request"]["events"] == body["events"], "the stored request lost its events: %s" % done["request"])
    for key in ("cca_accuracy", "brightness_accuracy", "d_m", "sigma", "v_cons_px_s"):
        check(done["report"][key] == own["report"][key],
              "%s: %s from the lab's file, %s from the server's own recording" % (key, done["report"][key], own["report"][key]))
    print("lab GDF (OpenViBE codes): trained CCA %.3f, brightness %.3f, identical to the server's own recording" % (
        done["report"]["cca_accuracy"], done["report"]["brightness_accuracy"]))


def limits_and_config(reach, work):
    conf = os.path.join(work, "reach.conf")
    with open(conf, "w") as f:
        f.write("# the flag's spelling, as --help shows it\nlog-format = text\nmax-body-kib = 2\nmax_upload_mib = 1\n")
    with Server(reach, extra_args=["--config", conf], log_format=None) as srv:
        tok = srv.admin
        sid = srv.create_subject(tok, "LIM1")["id"]
        # 3 000 bytes of garbage GDF: under the 1 MiB upload limit, so the reader answers (422).
        r = srv.call("POST", "/api/v1/subjects/%d/recordings" % sid, tok, raw=b"\x00" * 3000,
                     headers={"Content-Type": "application/octet-stream"}, params={"format": "gdf"})
        check(r.status_code == 422, "a 3000-byte upload under a 1 MiB limit got %d: %s" % (r.status_code, r.text[:200]))
        srv.call("POST", "/api/v1/subjects/%d/recordings" % sid, tok, raw=b"\x00" * (1024 * 1024 + 1),
                 headers={"Content-Type": "application/octet-stream"}, params={"format": "gdf"}, expect=413)
        srv.call("PATCH", "/api/v1/subjects/%d" % sid, tok, {"notes": "x" * 3000}, expect=413)
        with open(srv.log_path, "rb") as f:
            first = f.readline().decode()
        check(not first.startswith("{"), "log-format = text gave a JSON log: %s" % first)
        check(srv.stop() == 0, "exit code")
    print("limits: 3000-byte upload 422 (not 413), 1 MiB + 1 upload 413, 3000-byte JSON 413; config file log-format accepted")


def shutdown_error(reach):
    with Server(reach) as srv:
        tok = srv.admin
        sid = srv.create_subject(tok, "SD1")["id"]
        srv.wait_calibration(tok, srv.start_calibration(tok, sid, 2)["id"])
        body = {"subject_id": sid, "method": "dv", "task": "single", "source": {"kind": "virtual"}, "pace": "realtime"}
        running = srv.call("POST", "/api/v1/sessions", tok, dict(body, autostart=True), expect=201).json()
        waiting = srv.call("POST", "/api/v1/sessions", tok, body, expect=201).json()
        srv.wait_session_state(tok, running["id"], "running", 10, "running")
        time.sleep(1.0)
        check(srv.stop() == 0, "SIGTERM exit code")
        logged = [l for l in srv.log_lines() if l.get("event") == "session.state" and l.get("session_id") == running["id"]]
        check(logged and "stopped while the session ran" in logged[-1].get("reason", ""), "logged %s" % logged[-1:])
        srv.start()  # the same database
        for s in (running, waiting):
            got = srv.call("GET", "/api/v1/sessions/%d" % s["id"], tok, expect=200, schema="schemas/session.json").json()
            check(got["state"] == "aborted" and got["error"] and got["error"]["code"] == "server.shutdown",
                  "session %d after SIGTERM: state %s, error %s" % (s["id"], got["state"], got["error"]))
        check(srv.stop() == 0, "exit code")
    print("SIGTERM: the running and the waiting session stored aborted with server.shutdown")


def main(reach):
    with scratch_dir("reach-offline-") as work:
        with Server(reach) as srv:
            model_import(srv, reach, srv.admin, work)
            lab_recording(srv, srv.admin)
            check(srv.stop() == 0, "exit code")
        limits_and_config(reach, work)
        shutdown_error(reach)


if __name__ == "__main__":
    run(main)
