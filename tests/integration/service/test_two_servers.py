"""Two `reach serve` processes, two stations, on one PostgreSQL database of the tests' fixture:
the first bootstraps the admin token and the second does not; tokens issued by one are good on the
other at once, and a revocation counts there within seconds; a subject created and calibrated
through the first is used by a fast session on the second, whose trials the first lists; the
calibration's recording is served by the first only (the second answers 409 recording.elsewhere); a
realtime session of the second answers the first's control routes and WebSocket with 409
session.elsewhere naming its owner's URL, and both list it with its owner; the WebSocket of a
calibration running on the first is 409 on the second; SIGKILL of the second
mid-trial: the first marks that trial and session aborted (steps kept) within 60 s, and its own
session runs on.

usage: test_two_servers.py REACH"""
import os
import time

import websocket

from reach_service import LIVE, check, fresh_postgresql_database, run, scratch_dir, station, wait_for


def realtime_session(srv, token, subject_id, seed):
    return srv.call("POST", "/api/v1/sessions", token, {
        "subject_id": subject_id, "method": "proposed", "task": "single", "source": {"kind": "virtual"},
        "pace": "realtime", "seed": seed, "autostart": True}, expect=201).json()


def running_trial(srv, token, session_id, timeout_s=30):
    return wait_for(lambda: srv.call("GET", "/api/v1/trials", token,
                                     params={"session_id": session_id, "status": "running"}).json()["items"],
                    timeout_s, "a running trial of session %d on %s" % (session_id, srv.base))[0]


def check_ws_elsewhere(elsewhere, owner, path, token):
    """The WebSocket at `path` is refused 409 by the server that does not run it and opens on
    its owner."""
    try:
        elsewhere.ws(path, token).close()
        check(False, "%s opened %s, which %s runs" % (elsewhere.base, path, owner.base))
    except websocket.WebSocketBadStatusException as e:
        check(e.status_code == 409, "%s answered %s with %s" % (elsewhere.base, path, e))
    owner.ws(path, token).close()


def main(reach):
    url = fresh_postgresql_database("reach_two_servers")
    with scratch_dir("reach-two-servers-") as tmp:
        with station(reach, tmp, "station-a", url) as a:
            tok = a.admin
            with station(reach, tmp, "station-b", url, admin=tok) as b:
                # One admin token for the database, made by the first server only.
                check(os.path.exists(os.path.join(a.var, "admin.token")), "station-a made no admin token")
                check(not os.path.exists(os.path.join(b.var, "admin.token")), "station-b made a second admin token")
                me = b.call("GET", "/api/v1/me", tok, expect=200).json()
                check(me["role"] == "admin" and me["server_id"] == "station-b", "b's /me: %s" % me)
                # A token issued by b is good on a at once; revoked on b, a refuses it within a
                # heartbeat or two.
                op = b.token(tok, "operator", "bench b")
                check(a.call("GET", "/api/v1/me", op).status_code == 200, "a refuses b's new token")
                short = b.call("POST", "/api/v1/tokens", tok, {"role": "supervisor", "label": "short"}, expect=201).json()
                check(a.call("GET", "/api/v1/me", short["token"]).status_code == 200, "a refuses b's second token")
                b.call("DELETE", "/api/v1/tokens/%d" % short["id"], tok, expect=204)
                revoked = time.time()
                wait_for(lambda: a.call("GET", "/api/v1/me", short["token"]).status_code == 401, 10,
                         "a to refuse the token b revoked")
                print("a refused the token b revoked after %.1f s" % (time.time() - revoked))

                # Calibrated through a, used by a fast session on b; a lists its trials.
                subject, cal = a.calibrated_subject(op, "C01", 3)
                check(cal["owner"] == "station-a", "the calibration's owner: %s" % cal["owner"])
                # Its recording's files are in a's var directory: b sends the client there.
                data = "/api/v1/recordings/%d/data" % cal["recording_id"]
                r = b.call("GET", data, op)
                check(r.status_code == 409 and r.json()["error"]["code"] == "recording.elsewhere" and
                      r.json()["error"]["owner"] == {"server_id": "station-a", "url": a.base},
                      "the recording's data through b: %d %s" % (r.status_code, r.text[:300]))
                check(a.call("GET", data, op).status_code == 200, "a does not serve its own recording")
                r = b.call("POST", "/api/v1/sessions", op, {
                    "subject_id": subject["id"], "method": "proposed", "task": "single", "pace": "fast",
                    "source": {"kind": "recording", "recording_id": cal["recording_id"]}})
                check(r.status_code == 409 and r.json()["error"]["code"] == "recording.elsewhere" and
                      r.json()["error"]["field"] == "source.recording_id",
                      "a replay of a's recording on b: %d %s" % (r.status_code, r.text[:300]))
                fast = b.call("POST", "/api/v1/sessions", op, {
                    "subject_id": subject["id"], "method": "proposed", "task": "single", "n_trials": 8,
                    "source": {"kind": "virtual"}, "pace": "fast", "seed": 5, "autostart": True}, expect=201).json()
                done = b.wait_session_end(op, fast["id"], timeout_s=180)
                check(done["state"] == "finished", "the fast session on b ended %s: %s" % (done["state"], done["error"]))
                check(done["model_id"] == cal["model_id"], "b used model %s, not a's calibration's %s" % (
                    done["model_id"], cal["model_id"]))
                trials = a.call("GET", "/api/v1/trials", op, params={"session_id": fast["id"], "limit": 500}).json()["items"]
                check(len(trials) >= 8, "a lists %d trials of b's session" % len(trials))
                print("fast session %d on station-b: %d trials, listed by station-a" % (fast["id"], len(trials)))

                # A realtime session on b: a sends its clients to b.
                rt = realtime_session(b, op, subject["id"], 7)
                trial = running_trial(b, op, rt["id"])
                r = a.call("POST", "/api/v1/sessions/%d/pause" % rt["id"], op)
                err = r.json()["error"]
                check(r.status_code == 409 and err["code"] == "session.elsewhere", "pause through a: %d %s" % (
                    r.status_code, err))
                check(err["owner"] == {"server_id": "station-b", "url": b.base},
                      "the owner named: %s (b is %s)" % (err["owner"], b.base))
                check_ws_elsewhere(a, b, "/ws/sessions/%d" % rt["id"], op)
                for srv in (a, b):
                    listed = {s["id"]: s for s in srv.call("GET", "/api/v1/sessions", op, params={"state": "running"}).json()["items"]}
                    check(rt["id"] in listed, "%s does not list b's running session" % srv.base)
                    check(listed[rt["id"]]["owner"] == "station-b" and listed[rt["id"]]["owner_url"] == b.base,
                          "%s lists it with owner %s at %s" % (srv.base, listed[rt["id"]]["owner"], listed[rt["id"]]["owner_url"]))

                # A calibration running on a: b sends its watchers to a.
                other = a.create_subject(op, "C02")
                running_cal = a.start_calibration(op, other["id"], 4, pace="realtime")
                check_ws_elsewhere(b, a, "/ws/calibrations/%d" % running_cal["id"], op)

                # a runs a session of its own meanwhile: it must survive b's death.
                own = realtime_session(a, op, subject["id"], 9)
                running_trial(a, op, own["id"])

                # SIGKILL b mid-trial: a ends b's work.
                wait_for(lambda: a.call("GET", "/api/v1/trials/%d" % trial["id"], op).json().get("steps"), 20,
                         "stored steps of b's running trial")
                killed = time.time()
                b.kill()
                ended = wait_for(lambda: (lambda t: t if t["status"] != "running" else None)(
                    a.call("GET", "/api/v1/trials/%d" % trial["id"], op).json()), 60,
                    "station-a to mark b's trial %d aborted" % trial["id"])
                took = time.time() - killed
                print("b killed; a marked its trial %s after %.1f s" % (ended["status"], took))
                check(ended["status"] == "aborted", "b's trial ended %s" % ended["status"])
                check(len(ended["steps"]) >= 1, "the aborted trial kept no steps")
                ses = a.session(op, rt["id"])
                check(ses["state"] == "aborted" and ses["error"]["code"] == "server.lost",
                      "b's session on a: %s %s" % (ses["state"], ses["error"]))
                check(ses["owner_url"] is None, "a still names a URL for dead b: %s" % ses["owner_url"])
                check(a.session(op, own["id"])["state"] in LIVE, "a's own session ended with b")
                lost = [e for e in a.log_lines() if e.get("event") == "cluster.server_recovered"]
                check(len(lost) == 1 and lost[0].get("server_id") == "station-b", "a's log of the recovery: %s" % lost)
                a.call("POST", "/api/v1/sessions/%d/stop" % own["id"], op, expect=200)


if __name__ == "__main__":
    run(main)
