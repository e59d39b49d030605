"""Soak (a benchmark, not a test): REACH_SOAK_MINUTES (default 30) of mixed load on one server —
fast sessions started back to back (2 at a time), one realtime session restarted whenever it
ends, 10 WebSocket viewers, and REST reads (trials, summary, metrics) — with the server's
memory, the realtime step jitter and decode latency, and the errors sampled every minute.
Prints one line a minute and `soak_*: value unit` figures at the end, including the memory
trend (least-squares slope over the second half, MiB per 10 min). RSS swings by ~7 MiB with the
number of live sessions (each holds its simulated arm), so it is also sampled every 5 s and the
trend is fitted to those samples too, so that one low minute sample does not read as growth."""
import json
import os
import sys
import threading
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests", "integration", "service"))
from reach_service import LIVE, Server, wait_for  # noqa: E402
from service_load import quantile_from_metrics  # noqa: E402

MINUTES = float(os.environ.get("REACH_SOAK_MINUTES", "30"))


def main(reach):
    errors = []
    stop = threading.Event()
    with Server(reach, extra_args=["--max-live-sessions", "16"]) as srv:
        try:
            tok = srv.admin
            subject, _ = srv.calibrated_subject(tok, "SOAK", 1)
            base = {"subject_id": subject["id"], "task": "single", "source": {"kind": "virtual"}, "autostart": True}
            counts = {"fast": 0, "realtime": 0, "reads": 0, "ws_messages": 0}

            def fast_worker(k):
                i = 0
                while not stop.is_set():
                    try:
                        s = srv.call("POST", "/api/v1/sessions", tok, dict(base, method=("proposed", "dav", "dv")[i % 3],
                                                                          pace="fast", seed=k * 100000 + i, n_trials=2)).json()
                        wait_for(lambda: srv.session(tok, s["id"])["state"] not in ("created", "running"), 120,
                                 "fast session", poll_s=0.5)
                        counts["fast"] += 1
                    except Exception as e:  # noqa: BLE001 - every failure is counted and printed
                        errors.append("fast: %s" % e)
                    i += 1

            def realtime_worker():
                while not stop.is_set():
                    try:
                        s = srv.call("POST", "/api/v1/sessions", tok, dict(base, method="proposed", pace="realtime", n_trials=1)).json()
                        live[0] = s
                        wait_for(lambda: stop.is_set() or srv.session(tok, s["id"])["state"] not in LIVE, 120,
                                 "realtime session", poll_s=0.5)
                        counts["realtime"] += 1
                    except Exception as e:  # noqa: BLE001
                        errors.append("realtime: %s" % e)

            def viewer():
                while not stop.is_set():
                    s = live[0]
                    if not s:
                        time.sleep(0.2)
                        continue
                    try:
                        ws = srv.ws(s["ws"], tok)
                        ws.settimeout(2)
                        while not stop.is_set():
                            try:
                                m = json.loads(ws.recv())
                            except Exception:  # noqa: BLE001 - a closed or silent socket: reconnect
                                break
                            counts["ws_messages"] += 1
                            if m.get("type") == "session" and m.get("state") in ("finished", "stopped", "aborted", "failed"):
                                break
                        ws.close()
                    except Exception as e:  # noqa: BLE001
                        errors.append("viewer: %s" % e)
                        time.sleep(1)

            def reader():
                while not stop.is_set():
                    try:
                        srv.call("GET", "/api/v1/trials", tok, params={"limit": 100})
                        srv.call("GET", "/api/v1/results/summary", tok, params={"subject_id": subject["id"]})
                        counts["reads"] += 2
                    except Exception as e:  # noqa: BLE001
                        errors.append("reader: %s" % e)
                    time.sleep(0.5)

            live = [None]
            threads = [threading.Thread(target=fast_worker, args=(k,), daemon=True) for k in range(2)]
            threads += [threading.Thread(target=realtime_worker, daemon=True), threading.Thread(target=reader, daemon=True)]
            threads += [threading.Thread(target=viewer, daemon=True) for _ in range(10)]
            for t in threads:
                t.start()
            samples = []
            fine = []  # (s, MiB) every 5 s
            t0 = time.time()
            next_sample = t0 + 60
            next_fine = t0 + 5
            while time.time() - t0 < MINUTES * 60:
                time.sleep(max(0.0, min(next_fine, next_sample) - time.time()))
                if time.time() >= next_fine:
                    fine.append((time.time() - t0, srv.memory_kib() / 1024.0))
                    next_fine += 5
                if time.time() >= next_sample:
                    metrics = srv.call("GET", "/metrics", tok).text
                    j99, _ = quantile_from_metrics(metrics, "reach_realtime_step_jitter_seconds", 0.99)
                    d99, _ = quantile_from_metrics(metrics, "reach_decode_step_seconds", 0.99)
                    rss = srv.memory_kib() / 1024.0
                    samples.append((time.time() - t0, rss))
                    print("minute %2d: rss %.1f MiB, fast %d, realtime %d, reads %d, ws %d, jitter p99 %.2f ms, decode p99 %.0f us, errors %d"
                          % (len(samples), rss, counts["fast"], counts["realtime"], counts["reads"], counts["ws_messages"],
                             j99 * 1e3, d99 * 1e6, len(errors)), flush=True)
                    next_sample += 60
            stop.set()
            for t in threads:
                t.join(30)
            def trend(points):  # least-squares slope of the second half, MiB per 10 min
                half = points[len(points) // 2:]
                if len(half) < 2:
                    return 0.0
                mx = sum(x for x, _ in half) / len(half)
                my = sum(y for _, y in half) / len(half)
                return sum((x - mx) * (y - my) for x, y in half) / max(sum((x - mx) ** 2 for x, _ in half), 1e-9) * 600

            slope = trend(samples)
            print("soak_minutes: %.0f" % MINUTES)
            print("soak_sessions: %d fast, %d realtime" % (counts["fast"], counts["realtime"]))
            print("soak_rest_reads: %d" % counts["reads"])
            print("soak_ws_messages: %d" % counts["ws_messages"])
            print("soak_rss_first_last: %.1f -> %.1f MiB" % (samples[0][1], samples[-1][1]) if samples else "soak_rss: none")
            print("soak_rss_trend_second_half: %+.2f MiB per 10 min" % slope)
            print("soak_rss_trend_second_half_5s: %+.2f MiB per 10 min (%d samples)" % (trend(fine), len(fine) - len(fine) // 2))
            if fine:
                print("soak_rss_max_first_last_half: %.1f -> %.1f MiB" % (max(y for _, y in fine[:len(fine) // 2] or fine),
                                                                       max(y for _, y in fine[len(fine) // 2:])))
            print("soak_errors: %d%s" % (len(errors), (" (first: %s)" % errors[0]) if errors else ""))
            srv.stop()
        finally:
            stop.set()


if __name__ == "__main__":
    main(sys.argv[1])
