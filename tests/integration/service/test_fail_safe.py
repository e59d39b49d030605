"""A realtime session never runs on unattended. (a) Its stimulus page reported frames and then
stops: after stimulus_timeout_s the session pauses with display.lost and the arm stops. (b) The
last operator's WebSocket goes away: after operator_absent_s it pauses with operator.absent. A
supervisor watching sees both."""
import json
import time

from reach_service import Server, check, receive_json, run, wait_for


def wait_alert(ws, kind, timeout_s):
    """Seconds until the alert of this kind, and the reason of the pause that came with it."""
    t0 = time.time()
    took, reason = None, None
    while time.time() - t0 < timeout_s and (took is None or reason is None):
        m = receive_json(ws, timeout_s)
        if m["type"] == "alert" and m["kind"] == kind:
            took = time.time() - t0
        if m["type"] == "session" and m["state"] == "paused":
            reason = m["reason"]
    return took, reason


def logged_pause_reasons(srv, session_id):
    reasons = []
    for line in srv.log_lines():
        if line.get("event") == "session.state" and line.get("session_id") == session_id and line.get("state") == "paused":
            reasons.append(line.get("reason"))
    return reasons


def main(reach):
    with Server(reach, extra_args=["--stimulus-timeout-s", "1.5", "--operator-absent-s", "1.5"]) as srv:
        tok = srv.admin
        sup = srv.token(tok, "supervisor", "watch")
        subject, _ = srv.calibrated_subject(tok, "FS1", 2, timeout_s=60)
        body = {"subject_id": subject["id"], "method": "dav", "task": "single", "source": {"kind": "virtual"}, "pace": "realtime"}

        # (a) The stimulus page falls silent.
        s = srv.call("POST", "/api/v1/sessions", tok, body, expect=201).json()
        page = srv.ws(s["ws"], tok)
        watch = srv.ws(s["ws"], sup)
        page.send(json.dumps({"type": "control", "action": "start"}))
        for _ in range(3):
            page.send(json.dumps({"type": "frames", "refresh_hz": 60, "frames": 60, "dropped": 0,
                                  "intervals_ms": {"mean": 16.7, "sd": 0.1, "p99": 17.0, "max": 17.2}}))
            time.sleep(0.5)
        check(srv.session(tok, s["id"])["state"] == "running", "not running while frames come")
        took, reason = wait_alert(watch, "display.lost", 6)
        check(took is not None, "no display.lost alert after the frames stopped")
        check(reason is not None and "stimulus page" in reason, "the pause's reason is %r, not the display's loss" % reason)
        srv.wait_session_state(tok, s["id"], "paused", 2, "paused after display.lost")
        srv.call("POST", "/api/v1/sessions/%d/stop" % s["id"], tok, expect=200)
        page.close()
        watch.close()

        # (b) The operator goes away (the supervisor does not count as one).
        s = srv.call("POST", "/api/v1/sessions", tok, body, expect=201).json()
        op = srv.ws(s["ws"], tok)
        watch = srv.ws(s["ws"], sup)
        op.send(json.dumps({"type": "control", "action": "start"}))
        time.sleep(2.5)
        check(srv.session(tok, s["id"])["state"] == "running", "paused with the operator there")
        op.close()
        took2, reason2 = wait_alert(watch, "operator.absent", 6)
        check(took2 is not None, "no operator.absent alert after the operator left")
        check(reason2 is not None and "no operator" in reason2, "the pause's reason is %r, not the operator's absence" % reason2)
        srv.wait_session_state(tok, s["id"], "paused", 2, "paused without operator")
        watch.close()
        # The log says why each session paused, and the store kept both alerts as events.
        for sid, want in ((s["id"] - 1, "stimulus page"), (s["id"], "no operator")):
            logged = logged_pause_reasons(srv, sid)
            check(logged and all(want in r for r in logged), "session %d logged pause reasons %s" % (sid, logged))
            kind = "display.lost" if sid == s["id"] - 1 else "operator.absent"
            wait_for(lambda: kind in [e["kind"] for e in srv.call("GET", "/api/v1/events", tok, params={"session_id": sid},
                                                                   expect=200).json()["items"]],
                     5, "the %s event of session %d in the store" % (kind, sid))
        print("fail safe: display.lost %.1f s and operator.absent %.1f s after the cause (limits 1.5 s), both paused" % (took, took2))
        check(srv.stop() == 0, "exit code")


if __name__ == "__main__":
    run(main)
