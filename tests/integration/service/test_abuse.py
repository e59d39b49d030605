"""The REST/WS abuse suite on a real server. Invalid UTF-8, request-smuggling shapes, path
traversal on the static files (with a secret next to the web root), an oversized WebSocket
frame, 2000 idle connections, slow (slowloris) clients: each gets the documented error or a
closed connection, the server keeps answering, and its memory stays bounded."""
import os
import resource
import socket
import time

import websocket

from reach_service import Server, check, run, scratch_dir


def raw(port, data, timeout=5.0):
    """Sends bytes, returns what came back before the server closed or went quiet."""
    s = socket.create_connection(("127.0.0.1", port), timeout=timeout)
    s.sendall(data)
    out = b""
    try:
        while True:
            chunk = s.recv(65536)
            if not chunk:
                break
            out += chunk
    except socket.timeout:
        pass
    s.close()
    return out


def status_of(resp):
    return int(resp.split(b" ", 2)[1]) if resp.startswith(b"HTTP/1.1 ") else None


def main(reach):
    # 1200 client sockets here and as many in the server (which inherits the limit).
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    want = 4096 if hard == resource.RLIM_INFINITY else min(hard, 4096)
    if soft < want:
        resource.setrlimit(resource.RLIMIT_NOFILE, (want, hard))
    check(resource.getrlimit(resource.RLIMIT_NOFILE)[0] >= 2500,
          "this test needs 2500 open files; the hard limit is %s (raise it with ulimit -Hn)" % hard)
    with scratch_dir("reach-web-") as web:
        root = os.path.join(web, "site")
        os.makedirs(root)
        open(os.path.join(root, "index.html"), "w").write("<!doctype html><title>reach</title>")
        open(os.path.join(web, "secret.txt"), "w").write("TOP-SECRET")
        os.symlink(os.path.join(web, "secret.txt"), os.path.join(root, "link.txt"))
        with Server(reach, extra_args=["--web-root", root]) as srv:
            abuse(srv)


def abuse(srv):
    tok = srv.admin
    port = srv.port
    health = lambda: srv.call("GET", "/api/v1/health").status_code == 200
    peak = srv.memory_kib()

    # Invalid UTF-8 inside a JSON string.
    r = srv.call("POST", "/api/v1/subjects", tok, raw=b'{"code": "S\xff\xfe1"}', headers={"Content-Type": "application/json"})
    check(r.status_code == 400 and r.json()["error"]["code"] == "request.malformed_json", "invalid UTF-8 → %d %s" % (r.status_code, r.text[:200]))

    # Smuggling shapes: both Content-Length and Transfer-Encoding, two different lengths,
    # a bad chunk size. Each is refused (400) or the connection closed; never a second request.
    auth = ("Authorization: Bearer %s\r\n" % tok).encode()
    shapes = {
        "CL+TE": b"POST /api/v1/subjects HTTP/1.1\r\nHost: x\r\n" + auth + b"Content-Type: application/json\r\n"
                 b"Content-Length: 4\r\nTransfer-Encoding: chunked\r\n\r\n0\r\n\r\nGET /api/v1/tokens HTTP/1.1\r\nHost: x\r\n\r\n",
        "CL,CL": b"POST /api/v1/subjects HTTP/1.1\r\nHost: x\r\n" + auth + b"Content-Type: application/json\r\n"
                 b"Content-Length: 2\r\nContent-Length: 40\r\n\r\n{}",
        "bad chunk": b"POST /api/v1/subjects HTTP/1.1\r\nHost: x\r\n" + auth + b"Content-Type: application/json\r\n"
                     b"Transfer-Encoding: chunked\r\n\r\nzz\r\n{}\r\n0\r\n\r\n",
        "no version": b"GET /api/v1/health\r\n\r\n",
        "header folding": b"GET /api/v1/health HTTP/1.1\r\nHost: x\r\nX-A: 1\r\n continued\r\n\r\n",
    }
    for name, data in shapes.items():
        resp = raw(port, data, timeout=3)
        st = status_of(resp)
        # RFC 7230 §3.2.4 lets a server replace an obs-fold by spaces instead of refusing it.
        allowed = (None, 400, 200) if name == "header folding" else (None, 400)
        check(st in allowed, "%s → %s: %r" % (name, st, resp[:120]))
        check(resp.count(b"HTTP/1.1 ") <= 1, "%s: the server answered a smuggled second request: %r" % (name, resp[:300]))
    check(health(), "not answering after the smuggling shapes")

    # Path traversal on the static files: the secret beside the root never comes out.
    for path in ("/../secret.txt", "/%2e%2e/secret.txt", "/..%2fsecret.txt", "/%2e%2e%2fsecret.txt", "/link.txt",
                 "/..\\secret.txt", "/.%2e/secret.txt", "//../secret.txt", "/index.html/../../secret.txt"):
        resp = raw(port, ("GET %s HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n" % path).encode())
        check(b"TOP-SECRET" not in resp, "%s served the file outside the root" % path)
        check(status_of(resp) in (400, 404), "%s → %s" % (path, status_of(resp)))
    resp = raw(port, b"GET / HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
    check(status_of(resp) == 200 and b"<title>reach</title>" in resp, "the web root's index is not served")
    # The client's routes fall back to index.html; the API's never do.
    resp = raw(port, b"GET /supervisor HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
    check(status_of(resp) == 200 and b"<title>reach</title>" in resp, "client route without the fallback")
    for method in ("GET", "DELETE"):
        r = srv.call(method, "/api/v1/nowhere", tok)
        check(r.status_code == 404 and r.json()["error"]["code"] == "http.not_found",
              "%s of an unknown API path with a web root → %d %s" % (method, r.status_code, r.text[:100]))

    # An oversized WebSocket frame closes that connection; the server stays up.
    s = srv.create_subject(tok, "AB1")
    cal = srv.start_calibration(tok, s["id"], 1)
    ws = srv.ws(cal["ws"], tok)
    ws.recv()
    ws.send("x" * (200 * 1024))
    closed = False
    try:
        for _ in range(10):
            ws.recv()
    except (websocket.WebSocketConnectionClosedException, ConnectionError, OSError):
        closed = True
    check(closed or ws.status == 1009 or not ws.connected, "a 200 KiB frame did not close the connection")
    check(health(), "not answering after the oversized frame")

    # 900 idle connections and 100 slowloris clients trickling headers (together under the
    # 1024 connection cap): a normal request is still answered quickly.
    idle = [socket.create_connection(("127.0.0.1", port), timeout=2) for _ in range(900)]
    slow = []
    for _ in range(100):
        c = socket.create_connection(("127.0.0.1", port), timeout=2)
        c.sendall(b"GET /api/v1/health HTTP/1.1\r\nHost: x\r\nX-Slow: ")
        slow.append(c)
    t0 = time.time()
    ok = health()
    took = time.time() - t0
    peak = max(peak, srv.memory_kib())
    check(ok and took < 2.0, "with 900 idle and 100 slow clients a request took %.2f s (ok=%s)" % (took, ok))
    # Beyond the cap new connections are closed at once (not left hanging).
    extra = [socket.create_connection(("127.0.0.1", port), timeout=2) for _ in range(200)]
    closed_at_once = 0
    for c in extra[-20:]:
        c.settimeout(1.0)
        try:
            closed_at_once += c.recv(1) == b""
        except (socket.timeout, OSError):
            pass
    check(closed_at_once == 20, "beyond the connection cap only %d of 20 were closed at once" % closed_at_once)
    peak = max(peak, srv.memory_kib())
    for c in idle + slow + extra:
        c.close()
    time.sleep(0.5)
    check(health(), "not answering after the connection flood")
    peak = max(peak, srv.memory_kib())
    check(peak < 400 * 1024, "peak memory %.0f MiB" % (peak / 1024))
    print("abuse: UTF-8, %d smuggling shapes, 9 traversal paths, oversized frame, 900 idle + 100 slow clients "
          "(request answered in %.0f ms), connections beyond the cap closed at once; peak memory %.0f MiB" % (
              len(shapes), took * 1000, peak / 1024))
    check(srv.stop() == 0, "exit code")


if __name__ == "__main__":
    run(main)
