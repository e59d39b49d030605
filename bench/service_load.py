"""Load figures (a benchmark, not a test): 20 `fast` sessions at once plus 50 WebSocket clients
watching one `realtime` session, on this machine. Prints `name: value unit` lines: decode-step
latency p50/p99 (server histogram), the realtime session's step period jitter p99 (server
histogram), state-frame delivery latency p50/p99 over the 50 viewers (server send time in each
frame vs. the viewer's receive time, same clock), frames each viewer got and lost, and the
server's peak resident memory."""
import json
import os
import statistics
import sys
import threading
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests", "integration", "service"))
from reach_service import LIVE, Server  # noqa: E402

N_FAST = int(os.environ.get("REACH_LOAD_FAST", "20"))
N_VIEWERS = int(os.environ.get("REACH_LOAD_VIEWERS", "50"))
WATCH_S = float(os.environ.get("REACH_LOAD_SECONDS", "30"))


def quantile_from_metrics(text, name, q):
    buckets, count = [], 0
    for line in text.splitlines():
        if line.startswith(name + "_bucket{le=\""):
            le = line.split('"')[1]
            n = int(float(line.rsplit(" ", 1)[1]))
            buckets.append((float("inf") if le == "+Inf" else float(le), n))
        elif line.startswith(name + "_count "):
            count = int(float(line.split()[1]))
    if count == 0:
        return float("nan"), 0
    rank, lo, below = q * count, 0.0, 0
    for le, n in buckets:
        if n >= rank:
            if le == float("inf"):
                return lo, count
            return lo + (le - lo) * ((rank - below) / max(n - below, 1)), count
        lo, below = le, n
    return lo, count


def main(reach):
    with Server(reach, extra_args=["--max-live-sessions", "64", "--worker-threads", "2"]) as srv:
        tok = srv.admin
        subject, _ = srv.calibrated_subject(tok, "LOAD", 1)

        live = srv.call("POST", "/api/v1/sessions", tok, {"subject_id": subject["id"], "method": "proposed", "task": "multi",
                                                          "source": {"kind": "virtual"}, "pace": "realtime", "seed": 1,
                                                          "autostart": True}, expect=201).json()
        latencies, got, stop = [], [0] * N_VIEWERS, threading.Event()
        lock = threading.Lock()

        def viewer(i):
            ws = srv.ws(live["ws"], tok)
            ws.settimeout(5)
            mine = []
            while not stop.is_set():
                try:
                    m = json.loads(ws.recv())
                except Exception:
                    break
                if m.get("type") == "state" and "sent_ms" in m:
                    mine.append(time.time() * 1000.0 - m["sent_ms"])
                    got[i] += 1
            ws.close()
            with lock:
                latencies.extend(mine)

        threads = [threading.Thread(target=viewer, args=(i,), daemon=True) for i in range(N_VIEWERS)]
        for t in threads:
            t.start()
        time.sleep(2)
        fast = []
        t0 = time.time()
        for i in range(N_FAST):
            fast.append(srv.call("POST", "/api/v1/sessions", tok, {"subject_id": subject["id"], "method": ("proposed", "dav", "dv")[i % 3],
                                                                   "task": "single", "source": {"kind": "virtual"},
                                                                   "pace": "fast", "seed": 100 + i, "autostart": True},
                                 expect=201).json())
        peak = 0
        done_at = None
        while time.time() - t0 < max(WATCH_S, 5):
            peak = max(peak, srv.memory_kib())
            if done_at is None:
                states = [srv.session(tok, s["id"])["state"] for s in fast]
                if all(st not in LIVE for st in states):
                    done_at = time.time() - t0
            time.sleep(1)
        stop.set()
        for t in threads:
            t.join(10)
        metrics = srv.call("GET", "/metrics", tok).text
        p50, n_steps = quantile_from_metrics(metrics, "reach_decode_step_seconds", 0.5)
        p99, _ = quantile_from_metrics(metrics, "reach_decode_step_seconds", 0.99)
        r50, n_rt = quantile_from_metrics(metrics, "reach_realtime_decode_step_seconds", 0.5)
        r99, _ = quantile_from_metrics(metrics, "reach_realtime_decode_step_seconds", 0.99)
        j99, n_jitter = quantile_from_metrics(metrics, "reach_realtime_step_jitter_seconds", 0.99)
        jmax, _ = quantile_from_metrics(metrics, "reach_realtime_step_jitter_seconds", 1.0)
        dropped = [l for l in metrics.splitlines() if l.startswith("reach_ws_frames_dropped_total ")]
        latencies.sort()
        q = lambda p: latencies[min(len(latencies) - 1, int(p * len(latencies)))] if latencies else float("nan")
        print("service_load_fast_sessions: %d" % N_FAST)
        print("service_load_viewers: %d" % N_VIEWERS)
        print("service_load_fast_sessions_wall: %s s" % ("%.1f" % done_at if done_at else "> %.0f (not all finished)" % WATCH_S))
        print("service_load_decode_step_p50: %.1f us (%d steps)" % (p50 * 1e6, n_steps))
        print("service_load_decode_step_p99: %.1f us" % (p99 * 1e6))
        print("service_load_realtime_decode_step_p50: %.1f us (%d steps)" % (r50 * 1e6, n_rt))
        print("service_load_realtime_decode_step_p99: %.1f us" % (r99 * 1e6))
        print("service_load_realtime_step_jitter_p99: %.2f ms (%d periods; goal <= 5 ms)" % (j99 * 1e3, n_jitter))
        print("service_load_realtime_step_jitter_max_bucket: %.2f ms" % (jmax * 1e3))
        print("service_load_state_delivery_p50: %.2f ms" % q(0.5))
        print("service_load_state_delivery_p99: %.2f ms" % q(0.99))
        if got:
            print("service_load_state_frames_per_viewer_min: %d (%.0f s watched)" % (min(got), WATCH_S))
            print("service_load_state_frames_per_viewer_mean: %.0f" % statistics.mean(got))
        print("service_load_ws_frames_dropped: %s" % (dropped[0].split()[1] if dropped else "?"))
        if os.environ.get("REACH_LOAD_DEBUG"):
            prev = 0
            for line in metrics.splitlines():
                if line.startswith("reach_realtime_step_jitter_seconds_bucket"):
                    n = int(float(line.rsplit(" ", 1)[1]))
                    if n != prev:
                        print("  jitter", line.split('"')[1], n - prev)
                    prev = n
        print("service_load_peak_rss: %.1f MiB" % (peak / 1024.0))
        srv.stop()


if __name__ == "__main__":
    main(sys.argv[1])
