"""Live EEG over the WebSocket /ws/eeg (proto/eeg-stream.md). A bridge sends the
hello and binary frames of a synthetic 8 Hz SSVEP in real time; a realtime session whose
source is the stream decodes "right" and moves the cursor right; bad frames get the documented
stream.* errors with the connection kept; a second bridge is refused; when the bridge falls
silent the session reports eeg.stalled."""
import json
import math
import random
import struct
import threading
import time

import websocket

from reach_service import Server, check, receive_json, run

CHANNELS = ["Pz", "PO3", "POz", "PO4", "PO7", "O1", "Oz", "O2", "PO8"]
FS = 512


def frame(first, samples):
    """samples: list of n rows of len(CHANNELS) floats (interleaved order)."""
    head = struct.pack("<IHHIQHH", 0x31455352, 1, 24, 1, first, len(CHANNELS), len(samples))
    body = struct.pack("<%df" % (len(samples) * len(CHANNELS)), *[v for row in samples for v in row])
    return head + body


def ssvep(n0, n, freq_hz, rng):
    rows = []
    for i in range(n0, n0 + n):
        t = i / FS
        s = 4.0 * math.sin(2 * math.pi * freq_hz * t) + 2.0 * math.sin(2 * math.pi * 2 * freq_hz * t + 0.3)
        rows.append([s * (1.0 if c in ("O1", "Oz", "O2") else 0.6) + rng.gauss(0, 3.0) for c in CHANNELS])
    return rows


def main(reach):
    with Server(reach) as srv:
        tok = srv.admin
        subject, _ = srv.calibrated_subject(tok, "LIVE1", 1, timeout_s=60)
        body = {"subject_id": subject["id"], "method": "proposed", "task": "single", "source": {"kind": "stream"},
                "pace": "realtime", "targets": [[1000, 310]]}
        r = srv.call("POST", "/api/v1/sessions", tok, body, expect=409)
        check(r.json()["error"]["code"] == "stream.busy", "a stream session without a bridge: %s" % r.text)
        r = srv.call("POST", "/api/v1/sessions", tok, dict(body, pace="fast"), expect=422)

        bridge = srv.ws("/ws/eeg", tok, timeout_s=5)
        bridge.send(struct.pack("<I", 7), opcode=websocket.ABNF.OPCODE_BINARY)
        e = json.loads(bridge.recv())
        check(e["type"] == "error" and e["code"] == "stream.no_hello", "frame before hello: %s" % e)
        bridge.send(json.dumps({"type": "eeg.hello", "stream_id": 1, "srate_hz": FS, "channel_names": CHANNELS, "units": "uV"}))
        ready = json.loads(bridge.recv())
        check(ready["type"] == "eeg.ready" and ready["n_channels"] == 9, "hello answer %s" % ready)
        bridge.send(b"XXXX" + bytes(40), opcode=websocket.ABNF.OPCODE_BINARY)
        e = json.loads(bridge.recv())
        check(e["code"] == "stream.bad_magic", "bad magic: %s" % e)
        # A second bridge is refused.
        other = srv.ws("/ws/eeg", tok, timeout_s=5)
        e = json.loads(other.recv())
        check(e["code"] == "stream.busy", "second bridge: %s" % e)
        other.close()

        s = srv.call("POST", "/api/v1/sessions", tok, dict(body, autostart=True), expect=201).json()
        watch = srv.ws(s["ws"], tok)
        stop = threading.Event()
        sent = [0]

        def stream():
            rng = random.Random(1)
            t0 = time.time()
            n = 0
            while not stop.is_set():
                due = int((time.time() - t0) * FS)
                while n + 32 <= due:
                    bridge.send(frame(n, ssvep(n, 32, 8.0, rng)), opcode=websocket.ABNF.OPCODE_BINARY)
                    n += 32
                sent[0] = n
                time.sleep(0.01)

        th = threading.Thread(target=stream, daemon=True)
        th.start()
        steps, first_x, last_x = [], None, None
        deadline = time.time() + 12
        while time.time() < deadline and len(steps) < 12:
            m = receive_json(watch, 10)
            if m["type"] == "step":
                steps.append(m["class"])
            if m["type"] == "state" and m["phase"] == "moving":
                first_x = m["cursor"][0] if first_x is None else first_x
                last_x = m["cursor"][0]
        check(len(steps) >= 8, "only %d steps in 12 s of streaming" % len(steps))
        right = sum(1 for c in steps if c == 1)
        check(right * 4 >= len(steps) * 3, "an 8 Hz stream decoded as right in %d of %d steps: %s" % (right, len(steps), steps))
        check(last_x is not None and last_x > first_x + 30, "the cursor did not move right: %s → %s" % (first_x, last_x))
        print("stream: %d samples sent, %d of %d steps decoded right, cursor %.0f → %.0f px" % (sent[0], right, len(steps), first_x, last_x))
        # A bad frame mid-session (wrong channel count): error on the socket, session paused.
        stop.set()
        th.join()
        bad = struct.pack("<IHHIQHH", 0x31455352, 1, 24, 1, sent[0], 3, 1) + struct.pack("<3f", 1, 2, 3)
        bridge.send(bad, opcode=websocket.ABNF.OPCODE_BINARY)
        got_alert = False
        deadline = time.time() + 5
        while time.time() < deadline and not got_alert:
            m = receive_json(watch, 5)
            got_alert = m["type"] == "alert" and m["kind"] == "eeg.bad_input"
        check(got_alert, "no eeg.bad_input alert after a frame with the wrong channel count")
        srv.wait_session_state(tok, s["id"], "paused", 3, "paused")
        e = json.loads(bridge.recv())
        check(e["code"] == "stream.channel_count", "wrong channel count answered %s" % e)
        srv.call("POST", "/api/v1/sessions/%d/resume" % s["id"], tok, expect=200)
        # The bridge falls silent: the session says so.
        stalled = None
        deadline = time.time() + 10
        while time.time() < deadline and not stalled:
            m = receive_json(watch, 10)
            if m["type"] == "alert" and m["kind"] == "eeg.stalled":
                stalled = m
        check(stalled is not None, "no eeg.stalled alert after the bridge fell silent")
        print("stream: silence reported as eeg.stalled; bad frames and a second bridge refused")
        srv.call("POST", "/api/v1/sessions/%d/stop" % s["id"], tok, expect=200)
        watch.close()
        bridge.close()
        check(srv.stop() == 0, "exit code")


if __name__ == "__main__":
    run(main)
