"""The PostgreSQL server goes away under a running realtime session (pg_ctl stop: every
connection cut, the socket gone) for a few seconds, then comes back. The session pauses with a
db.unwritable alert and its arm comes to rest; REST answers 503 server.unavailable meanwhile;
when the server is back, the queued steps are written and the operator resumes; the session
finishes, and every step the operator's WebSocket was sent is in the store. The PostgreSQL
server is the test's own (the fixture's is shared by other tests).

usage: test_postgresql_outage.py REACH"""
import time

from reach_service import PrivatePostgreSQL, Server, check, receive_json, run, scratch_dir, wait_for


def main(reach):
    with PrivatePostgreSQL() as pg, scratch_dir("reach-pg-outage-") as var:
        srv = Server(reach, var_dir=var, extra_args=["--var", var, "--operator-absent-s", "0", "--stimulus-timeout-s", "0"])
        srv.db = pg.url
        with srv:
            tok = srv.admin
            subject, _ = srv.calibrated_subject(tok, "PGO", 2, timeout_s=60)
            s = srv.call("POST", "/api/v1/sessions", tok, {
                "subject_id": subject["id"], "method": "proposed", "task": "single", "n_trials": 1,
                "source": {"kind": "virtual"}, "pace": "realtime", "seed": 3, "autostart": True}, expect=201).json()
            ws = srv.ws(s["ws"], tok)
            seen = set()

            def take(m):
                if m["type"] == "step":
                    seen.add((m["trial_id"], m["k"]))
                return m

            while True:  # until a trial is moving and has stored steps
                m = take(receive_json(ws, 10))
                if m["type"] == "state" and m["phase"] == "moving" and m["t"] > 3.0:
                    break
            pg.stop_server()
            t_stop = time.time()
            alert, speeds = None, []
            deadline = time.time() + 15
            while time.time() < deadline and not (alert and len(speeds) >= 40):
                m = take(receive_json(ws, 10))
                if m["type"] == "alert" and m["kind"] == "db.unwritable":
                    alert = time.time() - t_stop
                if alert and m["type"] == "arm":
                    speeds.append(m["tcp_speed_mm_s"])
            check(alert is not None, "no db.unwritable alert within 15 s of the database going away")
            check(min(speeds[-10:]) < 0.5, "the arm did not come to rest: %s mm/s" % speeds[-10:])
            r = srv.call("GET", "/api/v1/sessions/%d" % s["id"], tok)
            check(r.status_code == 503 and r.json()["error"]["code"] == "server.unavailable" and "Retry-After" in r.headers,
                  "REST while the database is away: %d %s" % (r.status_code, r.text[:200]))
            print("database away: alert after %.1f s, the arm at rest (%.2f mm/s)" % (alert, speeds[-1]))

            pg.start_server()
            t_back = time.time()
            wait_for(lambda: srv.call("GET", "/api/v1/sessions/%d" % s["id"], tok).status_code == 200, 30,
                     "the server to read the database again")
            check(srv.session(tok, s["id"])["state"] == "paused", "the session did not stay paused")
            # A resume the server cannot store yet is refused (503): the operator retries.
            wait_for(lambda: srv.call("POST", "/api/v1/sessions/%d/resume" % s["id"], tok).status_code == 200, 30,
                     "the resume to be accepted")
            print("database back: resumed %.1f s after the start" % (time.time() - t_back))
            ws.settimeout(2)
            done = None
            deadline = time.time() + 120
            while time.time() < deadline and done is None:
                try:
                    m = take(receive_json(ws, 2))
                except Exception:  # noqa: BLE001 - a quiet moment: look at the session
                    m = {}
                if m.get("type") == "session" and m.get("state") not in ("running", "paused"):
                    done = m["state"]
            ws.close()
            check(done == "finished", "the session ended %s" % done)
            stored, _ = srv.stored_steps(tok, s["id"])
            lost = seen - stored
            check(seen and not lost, "%d of the %d steps the client was sent are not stored: %s" % (
                len(lost), len(seen), sorted(lost)[:5]))
            print("%d steps sent to the client, all stored" % len(seen))
            check(srv.stop() == 0, "reach serve did not stop cleanly")


if __name__ == "__main__":
    run(main)
