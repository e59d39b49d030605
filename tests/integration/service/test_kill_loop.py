"""SIGKILL at random points of fast sessions, 20 times in a row. Every time the database opens
cleanly (PRAGMA integrity_check, foreign keys), no trial that was stored is lost, no trial is
left running after the restart (interrupted ones are aborted, their steps kept and numbered
0..n-1), and the server comes back up."""
import random
import sqlite3
import time

from reach_service import Server, check, check_db, run


def db_state(path):
    """After SQLite's own checks: each trial's status by id, and each trial's step numbers."""
    check_db(path)
    con = sqlite3.connect(path)
    try:
        trials = {r[0]: r[1] for r in con.execute("SELECT id, status FROM trials")}
        ks = {}
        for tid, k in con.execute("SELECT trial_id, k FROM steps ORDER BY trial_id, k"):
            ks.setdefault(tid, []).append(k)
        return trials, ks
    finally:
        con.close()


def main(reach):
    rng = random.Random(20261213)
    # One var directory across the restarts: the same database and admin token.
    with Server(reach) as srv:
        tok = srv.admin
        subject, _ = srv.calibrated_subject(tok, "K1", 5, timeout_s=60)
        seen = {}
        aborted_with_steps = 0
        for i in range(20):
            for method in ("proposed", "dv"):
                srv.call("POST", "/api/v1/sessions", tok, {"subject_id": subject["id"], "method": method, "task": "single",
                                                          "source": {"kind": "virtual"}, "pace": "fast", "seed": i,
                                                          "autostart": True}, expect=201)
            time.sleep(rng.uniform(0.1, 1.5))
            srv.kill()
            trials, ks = db_state(srv.db)
            srv.start()
            after, ks = db_state(srv.db)
            lost = set(trials) - set(after)
            check(not lost, "round %d: trials %s lost at the restart" % (i, sorted(lost)))
            check(set(seen) <= set(after), "round %d: trials of earlier rounds lost" % i)
            running = [t for t, st in after.items() if st == "running"]
            check(not running, "round %d: trials %s still running after the restart" % (i, running))
            for tid, st in after.items():
                if trials.get(tid) == "running":
                    check(st == "aborted", "round %d: interrupted trial %d is %s" % (i, tid, st))
                    steps = ks.get(tid, [])
                    check(steps == list(range(len(steps))), "round %d: trial %d steps %s are not 0..n-1" % (i, tid, steps[:5]))
                    aborted_with_steps += bool(steps)
            seen = after
            sessions = srv.call("GET", "/api/v1/sessions", tok, params={"limit": 500}, expect=200).json()["items"]
            check(not [s for s in sessions if s["state"] in ("running", "paused")], "round %d: sessions still live" % i)
        print("kill loop: 20 SIGKILLs, %d trials stored, none lost, %d interrupted trials aborted with their steps" % (
            len(seen), aborted_with_steps))
        check(srv.stop() == 0, "exit code")


if __name__ == "__main__":
    run(main)
