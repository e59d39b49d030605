"""POST /api/v1/experiments runs the paper's study on a virtual cohort in the server; its
progress comes over /ws/experiments/{id}, its sessions and trials are stored like any others
(GET /trials, /results/summary), its summary has the `reach experiment --json` shape, and the
same analysis read from the database gives the same numbers. Here one subject (about 10 s)."""
from reach_service import Server, check, experiment_from_db, receive_json, run


def main(reach):
    with Server(reach) as srv:
        tok = srv.admin
        r = srv.call("POST", "/api/v1/experiments", tok, {"subjects": 1, "seed": 3}, expect=202,
                     schema="schemas/experiment-accepted.json")
        check(r.headers.get("Location") == "/api/v1/experiments/%d" % r.json()["id"], "Location %s" % r.headers.get("Location"))
        e = r.json()
        srv.call("POST", "/api/v1/experiments", tok, {"subjects": 1}, expect=409)
        ws = srv.ws(e["ws"], tok)
        hello = receive_json(ws)
        check(hello["type"] == "hello" and hello["experiment_id"] == e["id"], "hello %s" % hello)
        last = None
        while last is None or last["status"] == "running":
            m = receive_json(ws, 120)
            if m["type"] == "experiment":
                last = m
        ws.close()
        check(last["status"] == "done" and last["fraction"] == 1.0, "experiment ended %s" % last)
        done = srv.call("GET", "/api/v1/experiments/%d" % e["id"], tok, expect=200, schema="schemas/experiment.json").json()
        summary = done["summary"]
        for m in ("proposed", "dav", "dv"):
            check(summary["methods"][m]["single_reaching_time_s"] is not None, "no %s reaching time" % m)
        sessions = srv.call("GET", "/api/v1/sessions", tok, params={"limit": 100}, expect=200,
                            schema="schemas/session-list.json").json()["items"]
        mine = [s for s in sessions if s["config"].get("experiment_id") == e["id"]]
        check(len(mine) == 6 and all(s["state"] == "finished" for s in mine), "experiment sessions %s" % [s["state"] for s in mine])
        subject_id = mine[0]["subject_id"]
        trials = srv.call("GET", "/api/v1/trials", tok, params={"subject_id": subject_id, "limit": 500}, expect=200).json()["items"]
        check(len(trials) >= 8 * 3 + 3 * 3, "only %d trials stored" % len(trials))
        one = srv.call("GET", "/api/v1/trials/%d" % trials[0]["id"], tok, expect=200, schema="schemas/trial-detail.json").json()
        check(len(one["steps"]) == one["metrics"]["n_steps"], "stored steps %d vs n_steps %d" % (len(one["steps"]), one["metrics"]["n_steps"]))
        res = srv.call("GET", "/api/v1/results/summary", tok, params={"subject_id": subject_id}, expect=200,
                       schema="schemas/results-summary.json").json()
        check(res["methods"]["proposed"]["single"]["n_trials"] >= 8, "summary %s" % res["methods"]["proposed"])
        # The same analysis from the database (it reads the database, not the simulator),
        # while the server still owns the file: the same numbers as the experiment's.
        from_db, report = experiment_from_db(reach, srv.db)
        check(from_db["methods"] == summary["methods"], "from the database %s\nvs the experiment's %s" % (
            from_db["methods"], summary["methods"]))
        check(from_db["anova"] == summary["anova"], "ANOVA differs: %s vs %s" % (from_db["anova"], summary["anova"]))
        check("Trials read from the database" in report and "## Where the virtual cohort agrees" in report, "report.md")
        srv.call("GET", "/api/v1/experiments/%d" % e["id"], tok, expect=200)  # the server is unaffected
        print("experiment: 1 subject, %d trials stored, proposed single reaching %.2f s, wall %.1f s" % (
            len(trials), summary["methods"]["proposed"]["single_reaching_time_s"], summary["wall_s"]))
        check(srv.stop() == 0, "exit code")


if __name__ == "__main__":
    run(main)
