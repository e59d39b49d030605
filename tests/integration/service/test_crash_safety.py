"""Crash safety and shutdown. (a) SIGKILL in the middle of a fast session: after a restart the
database is consistent (PRAGMA integrity_check, foreign keys), the interrupted trial is
`aborted` with its steps kept, the session `aborted`. (b) SIGTERM during a realtime session:
exit 0, the running trial `aborted`, the session `aborted`, nothing lost."""
import signal
import time

from reach_service import Server, check, check_db, run, wait_for


def main(reach):
    # One var directory across the restarts: the same database and admin token.
    with Server(reach) as srv:
        op = srv.admin
        subject, _ = srv.calibrated_subject(op, "VS02", 2, expect=200)
        s = srv.call("POST", "/api/v1/sessions", op, {"subject_id": subject["id"], "method": "proposed", "task": "multi",
                                                      "source": {"kind": "virtual"}, "pace": "fast", "seed": 3,
                                                      "autostart": True}, expect=201).json()
        # Kill it once a trial has stored steps.
        def running_trial_with_steps():
            items = srv.call("GET", "/api/v1/trials", op, params={"session_id": s["id"], "status": "running"}).json()["items"]
            if not items:
                return None
            t = srv.call("GET", "/api/v1/trials/%d" % items[0]["id"], op).json()
            return t if len(t["steps"]) >= 10 else None
        before = wait_for(running_trial_with_steps, 60, "a running trial with 10 stored steps", poll_s=0.02)
        srv.kill()
        check_db(srv.db)

        srv.start()
        t = srv.call("GET", "/api/v1/trials/%d" % before["id"], op, expect=200).json()
        check(t["status"] == "aborted", "interrupted trial is %s, expected aborted" % t["status"])
        check(len(t["steps"]) >= len(before["steps"]), "steps lost: %d before the kill, %d after" % (len(before["steps"]), len(t["steps"])))
        check([x["k"] for x in t["steps"]] == list(range(len(t["steps"]))), "the kept steps are not 0..n-1")
        sess = srv.call("GET", "/api/v1/sessions/%d" % s["id"], op, expect=200).json()
        check(sess["state"] == "aborted", "killed session is %s" % sess["state"])
        print("SIGKILL: trial %d aborted with %d steps kept (%d seen before the kill); session aborted" % (
            t["id"], len(t["steps"]), len(before["steps"])))

        # SIGTERM during a realtime session.
        s2 = srv.call("POST", "/api/v1/sessions", op, {"subject_id": subject["id"], "method": "dav", "task": "single",
                                                       "source": {"kind": "virtual"}, "pace": "realtime", "seed": 4,
                                                       "autostart": True}, expect=201).json()
        wait_for(lambda: srv.call("GET", "/api/v1/trials", op, params={"session_id": s2["id"], "status": "running"}).json()["items"],
                 20, "a running realtime trial")
        time.sleep(1.5)
        t0 = time.time()
        rc = srv.stop(signal.SIGTERM)
        took = time.time() - t0
        check(rc == 0, "SIGTERM exit code %s" % rc)
        check(took < 10, "shutdown took %.1f s" % took)
        check_db(srv.db)
        srv.start()
        trials = srv.call("GET", "/api/v1/trials", op, params={"session_id": s2["id"]}, expect=200).json()["items"]
        check(trials and trials[-1]["status"] == "aborted", "trial after SIGTERM: %s" % [t["status"] for t in trials])
        check(trials[-1]["metrics"] is not None, "the aborted trial has no metrics")
        sess = srv.call("GET", "/api/v1/sessions/%d" % s2["id"], op, expect=200).json()
        check(sess["state"] == "aborted", "session after SIGTERM is %s" % sess["state"])
        events = srv.call("GET", "/api/v1/events", op, params={"limit": 500}, expect=200).json()["items"]
        check(any(e["kind"] == "server.stopped" for e in events), "no server.stopped event")
        print("SIGTERM: exit 0 in %.2f s, running trial aborted with metrics, session aborted" % took)
        check(srv.stop() == 0, "exit code")


if __name__ == "__main__":
    run(main)
