"""Several servers on one database (a benchmark, not a test): N fast sessions (default 20,
REACH_CLUSTER_FAST) on one server with its SQLite file, then N on each of two servers sharing one
PostgreSQL database (a throw-away server from tests/support/pg_test_server.sh, Unix socket,
durable: fsync on). For each run: the wall time from the first POST until every session ended,
the sessions that did not finish and the request errors, and whether every step a session
counted is stored (the steps of every trial read back through REST). Prints `name: value unit`
lines.

A soak of the same pair with a PostgreSQL restart in the middle is REACH_CLUSTER_RESTART=1: the
sessions run realtime and a WebSocket client per session counts the steps it is sent; after
the restart (the sessions pause with a db.unwritable alert and are resumed), every step a
client saw must be in the store, and each server's resident memory is printed before and
after."""
import json
import os
import sys
import tempfile
import threading
import time

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
sys.path.insert(0, os.path.join(ROOT, "tests", "integration", "service"))
from reach_service import LIVE, PrivatePostgreSQL, Server, station  # noqa: E402

N_FAST = int(os.environ.get("REACH_CLUSTER_FAST", "20"))


def run_fast(servers, tok, subject_id, label):
    errors, sessions = [], []
    lock = threading.Lock()

    def post(srv, i):
        try:
            s = srv.call("POST", "/api/v1/sessions", tok, {
                "subject_id": subject_id, "method": ("proposed", "dav", "dv")[i % 3], "task": "single",
                "source": {"kind": "virtual"}, "pace": "fast", "seed": 100 + i, "autostart": True})
            if s.status_code != 201:
                raise RuntimeError("POST /sessions: %d %s" % (s.status_code, s.text[:200]))
            with lock:
                sessions.append((srv, s.json()["id"]))
        except Exception as e:  # noqa: BLE001 - counted and printed
            errors.append(str(e))

    t0 = time.time()
    threads = [threading.Thread(target=post, args=(srv, k * 1000 + i)) for k, srv in enumerate(servers) for i in range(N_FAST)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    ended = {}
    deadline = time.time() + 600
    while len(ended) < len(sessions) and time.time() < deadline:
        for srv, sid in sessions:
            if sid not in ended:
                st = srv.session(tok, sid)["state"]
                if st not in LIVE:
                    ended[sid] = st
        time.sleep(0.5)
    wall = time.time() - t0
    not_finished = sum(1 for _, sid in sessions if ended.get(sid) != "finished")
    stored = counted = 0
    for srv, sid in sessions:
        keys, n = srv.stored_steps(tok, sid)
        stored += len(keys)
        counted += n
    print("cluster_%s_sessions: %d on %d server(s)" % (label, len(sessions), len(servers)))
    print("cluster_%s_wall: %.1f s" % (label, wall))
    print("cluster_%s_not_finished: %d" % (label, not_finished))
    print("cluster_%s_errors: %d%s" % (label, len(errors), (" (%s)" % errors[0]) if errors else ""))
    print("cluster_%s_steps_stored: %d of %d counted%s" % (label, stored, counted, "" if stored == counted else " (LOST)"))


def soak_restart(pg, servers, tok, subject_id):
    seen, alerts, stop = {}, [], threading.Event()
    lock = threading.Lock()
    sessions = []
    for k, srv in enumerate(servers):
        for i in range(2):
            s = srv.call("POST", "/api/v1/sessions", tok, {
                "subject_id": subject_id, "method": "proposed", "task": "single", "n_trials": 2,
                "source": {"kind": "virtual"}, "pace": "realtime", "seed": 10 * k + i, "autostart": True}, expect=201).json()
            sessions.append((srv, s["id"]))

    def watch(srv, sid):
        ws = srv.ws("/ws/sessions/%d" % sid, tok)
        ws.settimeout(2)
        while not stop.is_set():
            try:
                m = json.loads(ws.recv())
            except Exception:  # noqa: BLE001 - a quiet second; the loop checks stop
                continue
            with lock:
                if m.get("type") == "step":
                    seen.setdefault(sid, set()).add((m["trial_id"], m["k"]))
                elif m.get("type") == "alert":
                    alerts.append(m.get("kind"))
        ws.close()

    watchers = [threading.Thread(target=watch, args=x, daemon=True) for x in sessions]
    for t in watchers:
        t.start()
    rss_before = [srv.memory_kib() for srv in servers]
    time.sleep(8)
    t_restart = time.time()
    pg.restart_server()
    print("cluster_restart_pg_restart: %.1f s" % (time.time() - t_restart))
    resumed, ended = 0, {}
    deadline = time.time() + 300
    while len(ended) < len(sessions) and time.time() < deadline:
        for srv, sid in sessions:
            if sid in ended:
                continue
            r = srv.call("GET", "/api/v1/sessions/%d" % sid, tok)
            if r.status_code != 200:
                continue  # the store is still coming back (503)
            st = r.json()["state"]
            if st == "paused" and srv.call("POST", "/api/v1/sessions/%d/resume" % sid, tok).status_code == 200:
                resumed += 1
            elif st not in LIVE:
                ended[sid] = st
        time.sleep(0.5)
    time.sleep(1)
    stop.set()
    rss_after = [srv.memory_kib() for srv in servers]
    n_seen = n_lost = 0
    for srv, sid in sessions:
        stored, _ = srv.stored_steps(tok, sid)
        mine = seen.get(sid, set())
        n_seen += len(mine)
        n_lost += len(mine - stored)
    print("cluster_restart_sessions: %d on %d servers (realtime)" % (len(sessions), len(servers)))
    print("cluster_restart_ended: %s" % sorted(ended.values()))
    print("cluster_restart_db_alerts: %d (db.unwritable), %d resumes" % (alerts.count("db.unwritable"), resumed))
    print("cluster_restart_steps_seen_by_clients: %d" % n_seen)
    print("cluster_restart_steps_lost: %d" % n_lost)
    for srv, before, after in zip(servers, rss_before, rss_after):
        print("cluster_restart_rss_%s: %.1f -> %.1f MiB" % (os.path.basename(srv.var), before / 1024.0, after / 1024.0))


def main(reach):
    restart = os.environ.get("REACH_CLUSTER_RESTART") == "1"
    with tempfile.TemporaryDirectory(prefix="reach-cluster-") as tmp:
        if not restart:
            var = os.path.join(tmp, "sqlite")
            os.makedirs(var)
            with Server(reach, var_dir=var, extra_args=["--max-live-sessions", "64"]) as one:
                subject, _ = one.calibrated_subject(one.admin, "CL1", 1)
                run_fast([one], one.admin, subject["id"], "sqlite_1")
        busy = ["--max-live-sessions", "64"]
        with PrivatePostgreSQL(durable=True) as pg, station(reach, tmp, "station-a", pg.url, extra_args=busy) as a:
            with station(reach, tmp, "station-b", pg.url, admin=a.admin, extra_args=busy) as b:
                subject, _ = a.calibrated_subject(a.admin, "CL2", 1)
                if restart:
                    soak_restart(pg, [a, b], a.admin, subject["id"])
                else:
                    run_fast([a, b], a.admin, subject["id"], "postgresql_2")


if __name__ == "__main__":
    main(sys.argv[1])
