"""Issue 9 §1: SIGKILL at random points of fast sessions, 20 times in a row. Every time the
database opens cleanly (PRAGMA integrity_check, foreign keys), no trial that was stored is
lost, no trial is left running after the restart (interrupted ones are aborted, their steps
kept and numbered 0..n-1), and the server comes back up."""
import random
import shutil
import signal
import sqlite3
import tempfile
import time

from reach_service import Server, check, run, wait_for


def db_state(path):
    con = sqlite3.connect(path)
    try:
        check(con.execute("PRAGMA integrity_check").fetchone()[0] == "ok", "integrity_check failed")
        check(con.execute("PRAGMA foreign_key_check").fetchall() == [], "foreign keys broken")
        trials = {r[0]: r[1] for r in con.execute("SELECT id, status FROM trials")}
        ks = {}
        for tid, k in con.execute("SELECT trial_id, k FROM steps ORDER BY trial_id, k"):
            ks.setdefault(tid, []).append(k)
        return trials, ks
    finally:
        con.close()


def kill(srv):
    srv.proc.send_signal(signal.SIGKILL)
    srv.proc.wait()
    srv.proc.stdout.close()
    srv.log_file.close()
    srv.proc = None


def main(reach):
    rng = random.Random(20261213)
    var = tempfile.mkdtemp(prefix="reach-kill-")
    try:
        srv = Server(reach, var_dir=var).start()
        tok = srv.admin
        subject = srv.call("POST", "/api/v1/subjects", tok, {"code": "K1"}, expect=201).json()
        cal = srv.call("POST", "/api/v1/subjects/%d/calibrations" % subject["id"], tok,
                       {"source": {"kind": "virtual", "subject_seed": 5}, "pace": "fast"}, expect=202).json()
        wait_for(lambda: srv.call("GET", "/api/v1/calibrations/%d" % cal["id"], tok).json()["status"] == "done", 60, "calibration")
        seen = {}
        aborted_with_steps = 0
        for i in range(20):
            for method in ("proposed", "dv"):
                srv.call("POST", "/api/v1/sessions", tok, {"subject_id": subject["id"], "method": method, "task": "single",
                                                          "source": {"kind": "virtual"}, "pace": "fast", "seed": i,
                                                          "autostart": True}, expect=201)
            time.sleep(rng.uniform(0.1, 1.5))
            kill(srv)
            trials, ks = db_state(srv.db)
            srv = Server(reach, var_dir=var).start()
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
    finally:
        shutil.rmtree(var, ignore_errors=True)


if __name__ == "__main__":
    run(main)
