"""The whole product through REST + WebSocket and nothing else. A subject is calibrated on a
virtual subject (pace fast), then a single-target session of 8 targets and a multi-target
session run with each of the three methods (the same targets for each method), a WebSocket
client watches one of them, and the trials are read back with their metrics; the study's
analysis read from the database gives the same reaching times."""
import os
import statistics
import time

import yaml

from reach_service import SOURCE_DIR, Server, check, experiment_from_db, receive_json, run


def documented_csv_header():
    """The header row that openapi.yaml documents for GET /trials.csv (its first backquoted line
    after "Header row, exactly")."""
    doc = yaml.safe_load(open(os.path.join(SOURCE_DIR, "proto", "openapi.yaml"), encoding="utf-8"))
    text = doc["paths"]["/trials.csv"]["get"]["description"]
    after = text.split("Header row, exactly", 1)[1]
    return after.split("`", 2)[1]

METHODS = ("proposed", "dav", "dv")


def main(reach):
    with Server(reach) as srv:
        admin = srv.admin
        op = srv.token(admin, "operator", "e2e", schema="schemas/token-created.json")
        subject = srv.create_subject(op, "VS01", schema="schemas/subject.json", notes="virtual subject 1")

        # Calibration on a virtual subject, as fast as the CPU allows.
        done = srv.calibrate(op, subject["id"], 1, expect=200, schema="schemas/calibration.json")
        report = done["report"]
        print("calibration: CCA %.3f, brightness %.3f, K %d, sigma %.3f, v_cons %.2f px/s" % (
            report["cca_accuracy"], report["brightness_accuracy"], report["n_components"], report["sigma"],
            report["v_cons_px_s"]))
        check(report["cca_accuracy"] > 0.6, "4-class accuracy %.3f is implausibly low" % report["cca_accuracy"])
        v_cons = report["v_cons_px_s"]
        models = srv.call("GET", "/api/v1/subjects/%d/models" % subject["id"], op, expect=200).json()["items"]
        check(len(models) == 1 and models[0]["active"] and models[0]["id"] == done["model_id"], "the new model is not active")
        rec = srv.call("GET", "/api/v1/recordings/%d" % done["recording_id"], op, expect=200,
                       schema="schemas/recording.json").json()
        check(rec["origin"] == "calibration" and rec["n_channels"] == 9 and rec["n_samples"] > 100000, "recording %s" % rec)

        # Sessions: single (8 targets) and multi (3 trials), each method, same seed → same targets.
        # The single-target sessions keep the gaze path the deceleration criterion below was
        # measured with (larger_error); the multi-target ones take the default (axis_runs).
        sessions = {}
        for task in ("single", "multi"):
            for method in METHODS:
                source = {"kind": "virtual", "gaze_path": "larger_error"} if task == "single" else {"kind": "virtual"}
                s = srv.call("POST", "/api/v1/sessions", op,
                             {"subject_id": subject["id"], "method": method, "task": task,
                              "source": source, "pace": "fast", "seed": 7}, expect=201,
                             schema="schemas/session.json").json()
                sessions[(task, method)] = s
        targets = {task: {sessions[(task, m)]["config"]["targets"].__repr__() for m in METHODS} for task in ("single", "multi")}
        check(all(len(v) == 1 for v in targets.values()), "the methods got different targets")
        check(len(sessions[("single", "proposed")]["config"]["targets"]) == 8, "single-target session has not 8 targets")

        # Watch one session live over a WebSocket while it runs.
        watched = sessions[("single", "proposed")]
        ws = srv.ws(watched["ws"], op)
        hello = receive_json(ws)
        check(hello["type"] == "hello" and hello["session_id"] == watched["id"] and len(hello["stimuli"]) == 8, "hello %s" % hello)
        check(sorted({st["luminance"] for st in hello["stimuli"]}) == [180, 255], "proposed layout %s" % hello["stimuli"])
        # DV and DAV show the four bright stimuli only (paper II-E), at the indices they have.
        for method in ("dv", "dav"):
            w = srv.ws(sessions[("single", method)]["ws"], op)
            h = receive_json(w)
            w.close()
            check([(st["index"], st["luminance"]) for st in h["stimuli"]] == [(0, 255), (2, 255), (4, 255), (6, 255)],
                  "%s hello lists %s" % (method, [(st["index"], st["luminance"]) for st in h["stimuli"]]))
            check(sessions[("multi", method)]["config"]["source"].get("gaze_path") == "axis_runs",
                  "%s session source %s: axis_runs is the default" % (method, sessions[("multi", method)]["config"]["source"]))
        for s in sessions.values():
            srv.call("POST", "/api/v1/sessions/%d/start" % s["id"], op, expect=200)
        seen = {}
        while True:
            m = receive_json(ws, timeout_s=60)
            seen[m["type"]] = seen.get(m["type"], 0) + 1
            if m["type"] == "session" and m["state"] in ("finished", "failed", "stopped", "aborted"):
                check(m["state"] == "finished", "watched session ended %s: %s" % (m["state"], m.get("reason")))
                break
        ws.close()
        print("messages seen on the watched session:", dict(sorted(seen.items())))
        for t in ("state", "step", "arm", "trial"):
            check(seen.get(t, 0) > 0, "no %s message on the WebSocket" % t)

        for s in sessions.values():
            final = srv.wait_session_end(op, s["id"], timeout_s=300, expect=200)
            check(final["state"] == "finished", "session %d ended %s (%s)" % (s["id"], final["state"], final["error"]))

        # Read the trials back, check their metrics.
        print("task    method    trials hits  mean reach s  last-4 px  slow at end  tracking mm")
        summary = srv.call("GET", "/api/v1/results/summary", op, params={"subject_id": subject["id"]}, expect=200,
                           schema="schemas/results-summary.json").json()
        per_method_single = {}
        for (task, method), s in sorted(sessions.items()):
            trials = srv.call("GET", "/api/v1/trials", op, params={"session_id": s["id"], "limit": 500}, expect=200,
                              schema="schemas/trial-list.json").json()["items"]
            ended = [t for t in trials if t["status"] in ("hit", "failed")]
            if task == "single":
                per_method_single[method] = ended
            hits = [t for t in ended if t["status"] == "hit"]
            n_targets = 8 if task == "single" else 3
            check(len({t["index"] for t in ended}) == n_targets, "%s/%s: trials for %d targets, expected %d" % (
                task, method, len({t["index"] for t in ended}), n_targets))
            for t in ended:
                m = t["metrics"]
                check(m is not None and m["n_steps"] > 0, "trial %d has no metrics" % t["id"])
                check(m["tracking_error_mean_mm"] >= 0 and m["tracking_error_mean_mm"] < 50,
                      "trial %d tracking error %.1f mm" % (t["id"], m["tracking_error_mean_mm"]))
                if t["status"] == "hit":
                    limit = 40 if task == "single" else 200
                    check(0 < m["reaching_time_s"] <= limit, "trial %d reaching time %s" % (t["id"], m["reaching_time_s"]))
                    check(m["final_distance_px"] < 30, "trial %d hit but ended %.1f px away" % (t["id"], m["final_distance_px"]))
            # A trial read alone has its steps, each complete.
            one = srv.call("GET", "/api/v1/trials/%d" % ended[0]["id"], op, expect=200, schema="schemas/trial-detail.json").json()
            check(len(one["steps"]) == one["metrics"]["n_steps"], "trial %d: %d steps stored, metrics say %d" % (
                one["id"], len(one["steps"]), one["metrics"]["n_steps"]))
            # Every step says where the virtual subject looked; DV and DAV never at a dim stimulus.
            gazes = [st["gaze"] for st in one["steps"]]
            check(sum(g >= 0 for g in gazes) >= 0.8 * len(gazes), "trial %d gaze %s" % (one["id"], gazes))
            if method != "proposed":
                check(all(g < 0 or g % 2 == 0 for g in gazes), "%s trial %d looked at a dim stimulus: %s" % (method, one["id"], gazes))
            times = [t["metrics"]["reaching_time_s"] for t in hits]
            slow = [t["metrics"]["deceleration_success"] for t in hits]
            print("%-7s %-9s %6d %4d  %12s  %9.1f  %11s  %11.2f" % (
                task, method, len(ended), len(hits), "%.2f" % statistics.mean(times) if times else "-",
                statistics.mean(t["metrics"]["last4_distance_px"] for t in ended),
                "%.2f" % statistics.mean(slow) if slow else "-",
                statistics.mean(t["metrics"]["tracking_error_mean_mm"] for t in ended)))
            if task == "single":
                # Most targets hit within 40 s (failed tries are repeated and counted).
                check(len(hits) >= 5, "%s single: only %d of 8 targets hit" % (method, len(hits)))
                if method == "proposed":
                    # The proposed method's last 4 speeds are below v_cons in most trials
                    # (the paper: 87.5 %). Virtual subject 1 is the cohort's second weakest at
                    # brightness (61 %); over the cohort it is 61 % (README, "The paper's study").
                    check(all(t["metrics"]["deceleration_success"] is not None for t in hits if t["metrics"]["n_steps"] >= 4),
                          "proposed: deceleration_success missing")
                    decel = [t for t in hits if t["metrics"]["deceleration_success"]]
                    print("proposed single: %d of %d hits ended with the last 4 speeds below v_cons %.2f px/s" % (
                        len(decel), len(hits), v_cons))
                    check(2 * len(decel) > len(hits), "proposed: only %d of %d hits ended below v_cons %.2f px/s" % (
                        len(decel), len(hits), v_cons))
            agg = summary["methods"][method][task]
            check(agg["n_trials"] == len(ended) and agg["n_hits"] == len(hits), "summary disagrees with the trials")

        csv = srv.call("GET", "/api/v1/trials.csv", op, params={"subject_id": subject["id"]}, expect=200)
        check(csv.headers["Content-Type"].startswith("text/csv"), "CSV content type")
        lines = csv.text.strip().split("\n")
        check(len(lines) > 100, "CSV has %d lines" % len(lines))
        documented = documented_csv_header()
        check(lines[0].rstrip("\r") == documented, "CSV header %r\nopenapi.yaml documents %r" % (lines[0], documented))

        metrics = srv.call("GET", "/metrics", admin, expect=200).text
        for name in ("reach_decode_step_seconds_bucket", "reach_sessions_live", "reach_ws_clients",
                     "reach_ws_frames_dropped_total", "reach_db_write_seconds_count"):
            check(name in metrics, "/metrics lacks %s" % name)
        # Finished sessions leave memory within a monitor tick (their data is in the store).
        def held():
            text = srv.call("GET", "/metrics", admin, expect=200).text
            return [float(l.split()[1]) for l in text.splitlines() if l.startswith("reach_sessions_in_memory ")]
        deadline = time.time() + 5
        while time.time() < deadline and held() != [0.0]:
            time.sleep(0.1)
        check(held() == [0.0], "sessions still in memory after they finished: %s" % held())
        check(srv.stop() == 0, "reach serve did not exit 0 on SIGTERM")

        # The study's analysis of these sessions, read from the database.
        from_db, md = experiment_from_db(reach, srv.db)
        for method in METHODS:
            hits = [t["metrics"]["reaching_time_s"] for t in per_method_single[method] if t["status"] == "hit"]
            got = from_db["methods"][method]["single_reaching_time_s"]
            check(abs(got - statistics.mean(hits)) < 1e-9, "%s: analysis %.6f s vs the trials' mean %.6f s" % (
                method, got, statistics.mean(hits)))
        # The subject's model is found through its sessions: its v_cons is in the calibration table.
        check(("%.2f" % v_cons) in md, "report.md lacks the subject's v_cons %.2f" % v_cons)


if __name__ == "__main__":
    run(main)
