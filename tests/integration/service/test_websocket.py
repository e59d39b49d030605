"""The live WebSocket. Auth at the upgrade (no token, bad token, unknown session, foreign
Origin), the hello/session order, a supervisor who may only ping, the operator's control and
pointer-as-gaze messages moving a realtime session, and bad client messages answered with
documented errors while the connection stays open."""
import json
import time

import websocket

from reach_service import Server, check, receive_json, run


def upgrade_status(srv, path, token=None, origin=None, subprotocols=None):
    url = "ws://127.0.0.1:%d%s" % (srv.port, path)
    try:
        ws = websocket.create_connection(url, timeout=5, origin=origin,
                                         subprotocols=subprotocols or (["reach.v1", "bearer." + token] if token else None))
        ws.close()
        return 101
    except websocket.WebSocketBadStatusException as e:
        return e.status_code


def main(reach):
    with Server(reach) as srv:
        admin = srv.admin
        sup = srv.token(admin, "supervisor", "remote")
        subject = srv.create_subject(admin, "WS1")
        cal = srv.start_calibration(admin, subject["id"], 3)
        # The calibration channel: hello, then its progress until done.
        ws = srv.ws(cal["ws"], admin)
        hello = receive_json(ws)
        check(hello["type"] == "hello" and hello["calibration_id"] == cal["id"], "calibration hello %s" % hello)
        last = None
        while True:
            m = receive_json(ws, 30)
            if m["type"] == "calibration":
                last = m
                if m["status"] != "running":
                    break
        ws.close()
        check(last["status"] == "done" and last["fraction"] == 1.0 and "model_id" in last, "calibration end %s" % last)

        s = srv.call("POST", "/api/v1/sessions", admin, {"subject_id": subject["id"], "method": "proposed", "task": "single",
                                                        "source": {"kind": "gaze"}, "pace": "realtime", "seed": 5},
                     expect=201).json()
        path = s["ws"]
        check(upgrade_status(srv, path) == 401, "no token accepted")
        check(upgrade_status(srv, path, token="rt.1.bad") == 401, "bad token accepted")
        check(upgrade_status(srv, "/ws/sessions/9999", token=admin) == 404, "unknown session accepted")
        check(upgrade_status(srv, path, token=admin, origin="http://evil.example") == 403, "foreign Origin accepted")
        check(upgrade_status(srv, path, token=admin, origin="http://127.0.0.1:%d" % srv.port) == 101, "own Origin refused")
        check(upgrade_status(srv, path + "?token=" + admin, subprotocols=["reach.v1"]) == 101, "?token= refused")

        op = srv.ws(path, admin)
        check(op.subprotocol == "reach.v1", "server chose subprotocol %r" % op.subprotocol)
        watcher = srv.ws(path, sup)
        for ws, role in ((op, "admin"), (watcher, "supervisor")):
            h = receive_json(ws)
            check(h["type"] == "hello" and h["role"] == role and h["source"] == "gaze", "hello %s" % h)
            m = receive_json(ws)
            check(m["type"] == "session" and m["state"] == "created", "second message %s" % m)

        # A supervisor may watch and ping, nothing else.
        for msg in ({"type": "control", "action": "start"}, {"type": "gaze", "stimulus": 2}):
            watcher.send(json.dumps(msg))
            e = receive_json(watcher)
            check(e["type"] == "error" and e["code"] == "auth.forbidden", "supervisor %s → %s" % (msg["type"], e))
        watcher.send(json.dumps({"type": "ping"}))
        check(receive_json(watcher)["type"] == "pong", "supervisor ping")
        check(srv.session(admin, s["id"])["state"] == "created", "the supervisor changed the session")

        # Bad client messages: documented errors, the connection stays open.
        for raw, code in (("not json", "request.malformed_json"), ('{"no": "type"}', "request.missing_field"),
                          ('{"type": "teleport"}', "ws.unknown_type"), ('{"type": "gaze", "stimulus": 8}', "request.invalid_field"),
                          ('{"type": "control", "action": "start", "now": true}', "request.unknown_field"),
                          ('{"type": "control", "action": "explode"}', "request.invalid_field")):
            op.send(raw)
            e = receive_json(op)
            check(e["type"] == "error" and e["code"] == code, "%s → %s, expected %s" % (raw, e, code))

        # The operator starts it over the socket and looks at "right, bright" with the pointer:
        # the cursor moves right.
        op.send(json.dumps({"type": "control", "action": "start"}))
        start_x = None
        deadline = time.time() + 20
        moved = False
        gaze_sent = False
        while time.time() < deadline and not moved:
            m = receive_json(op, 10)
            if m["type"] == "state" and m["phase"] == "moving":
                if not gaze_sent:
                    op.send(json.dumps({"type": "gaze", "stimulus": 2}))
                    op.send(json.dumps({"type": "frames", "refresh_hz": 60.0, "frames": 120, "dropped": 0,
                                        "intervals_ms": {"mean": 16.7, "sd": 0.2, "p99": 17.1, "max": 17.5}}))
                    gaze_sent = True
                    start_x = m["cursor"][0]
                elif m["cursor"][0] > start_x + 40:
                    moved = True
        check(moved, "the cursor did not move right 40 px within 20 s of looking at 'right'")
        # The watcher got the same live stream.
        types = set()
        watcher.settimeout(5)
        for _ in range(200):
            types.add(receive_json(watcher)["type"])
            if {"state", "arm", "step"} <= types:
                break
        check({"state", "arm", "step"} <= types, "supervisor saw only %s" % types)
        op.send(json.dumps({"type": "control", "action": "stop"}))
        srv.wait_session_state(admin, s["id"], "stopped", 10, "stop")
        op.close()
        watcher.close()
        print("websocket: upgrade auth, supervisor read-only, errors, control and pointer-as-gaze checked")
        check(srv.stop() == 0, "exit code")


if __name__ == "__main__":
    run(main)
