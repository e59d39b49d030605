"""The database becomes unwritable under a running realtime session (another process holds its
write lock past the busy timeout). The session pauses with a db.unwritable alert and its arm
comes to rest; when the lock goes, the queued steps are written (none lost) and the operator
resumes the session."""
import sqlite3
import time

from reach_service import Server, check, receive_json, run


def main(reach):
    with Server(reach) as srv:
        tok = srv.admin
        subject, _ = srv.calibrated_subject(tok, "DBF", 2, timeout_s=60)
        s = srv.call("POST", "/api/v1/sessions", tok, {"subject_id": subject["id"], "method": "proposed", "task": "single",
                                                      "source": {"kind": "virtual"}, "pace": "realtime", "autostart": True},
                     expect=201).json()
        ws = srv.ws(s["ws"], tok)
        # Until a trial is moving.
        while True:
            m = receive_json(ws, 10)
            if m["type"] == "state" and m["phase"] == "moving" and m["t"] > 3.0:
                break
        lock = sqlite3.connect(srv.db, timeout=5, isolation_level=None)
        lock.execute("BEGIN EXCLUSIVE")
        t_lock = time.time()
        alert, speeds_after = None, []
        deadline = time.time() + 15
        while time.time() < deadline:
            m = receive_json(ws, 10)
            if m["type"] == "alert" and m["kind"] == "db.unwritable":
                alert = (m, time.time() - t_lock)
            if alert and m["type"] == "arm":
                speeds_after.append(m["tcp_speed_mm_s"])
                if len(speeds_after) >= 40:
                    break
        check(alert is not None, "no db.unwritable alert within 15 s of the lock")
        check(min(speeds_after[-10:]) < 0.5, "the arm did not come to rest: %s mm/s" % speeds_after[-10:])
        lock.execute("ROLLBACK")
        lock.close()
        srv.wait_session_state(tok, s["id"], "paused", 10, "paused")
        srv.call("POST", "/api/v1/sessions/%d/resume" % s["id"], tok, expect=200)
        time.sleep(2.0)
        srv.call("POST", "/api/v1/sessions/%d/stop" % s["id"], tok, expect=200)
        ws.close()
        trials = srv.call("GET", "/api/v1/trials", tok, params={"session_id": s["id"]}, expect=200).json()["items"]
        for t in trials:
            steps = srv.call("GET", "/api/v1/trials/%d" % t["id"], tok).json()["steps"]
            check([x["k"] for x in steps] == list(range(len(steps))), "trial %d lost steps: %s" % (t["id"], [x["k"] for x in steps]))
        print("store failure: alert %.1f s after the lock (busy timeout 2 s), arm at rest (%.2f mm/s), "
              "no step lost over %d trials, resumed" % (alert[1], min(speeds_after[-10:]), len(trials)))
        check(srv.stop() == 0, "exit code")


if __name__ == "__main__":
    run(main)
