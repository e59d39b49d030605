"""Drive a real `reach serve` on loopback for the headless tests: start it on a free port with
its own database, talk REST (requests) and WebSocket (websocket-client), validate against the
contract in proto/ (scripts/proto_check.py), stop it with a signal."""
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import requests
import websocket

SOURCE_DIR = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))
sys.path.insert(0, os.path.join(SOURCE_DIR, "scripts"))
import proto_check  # noqa: E402


class Failure(AssertionError):
    pass


def check(cond, what):
    if not cond:
        raise Failure(what)


class Server:
    """One `reach serve` process with a fresh var directory (kept when keep=True)."""

    def __init__(self, reach, var_dir=None, extra_args=(), env=None, log_format="json"):
        self.reach = reach
        self.own_dir = var_dir is None
        self.var = var_dir or tempfile.mkdtemp(prefix="reach-e2e-")
        self.db = os.path.join(self.var, "reach.db")
        self.extra_args = list(extra_args)
        self.env = env
        self.log_format = log_format  # None: the configuration's own (a --config file, say)
        self.proc = None
        self.port = None
        self.admin = None

    def start(self, timeout_s=30):
        env = {k: v for k, v in os.environ.items() if not k.startswith("REACH_")}
        env.update(self.env or {})
        self.log_path = os.path.join(self.var, "server.log")
        self.log_file = open(self.log_path, "ab")
        self.proc = subprocess.Popen(
            [self.reach, "serve", "--port", "0", "--db", self.db]
            + (["--log-format", self.log_format] if self.log_format else []) + self.extra_args,
            stdout=subprocess.PIPE, stderr=self.log_file, env=env, text=True)
        deadline = time.time() + timeout_s
        while time.time() < deadline:
            line = self.proc.stdout.readline()
            if not line:
                if self.proc.poll() is not None:
                    raise Failure("reach serve exited with %s; log:\n%s" % (self.proc.returncode, self.log()))
                continue
            if line.startswith("reach: serving on http://"):
                self.port = int(line.strip().rsplit(":", 1)[1])
            if line.startswith("reach: admin token"):
                self.admin = line.strip().rsplit(" ", 1)[1]
            if self.port and (self.admin or os.path.exists(os.path.join(self.var, "admin.token"))):
                break
        check(self.port, "the server printed no port")
        if not self.admin:
            with open(os.path.join(self.var, "admin.token")) as f:
                self.admin = f.read().strip()
        self.base = "http://127.0.0.1:%d" % self.port
        return self

    # `with Server(reach) as srv:` starts it, prints its log when the block fails, and always
    # kills what still runs and removes its own var directory.
    def __enter__(self):
        return self.start() if self.proc is None else self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is not None:
            print(self.log())
        self.cleanup()
        return False

    def log(self):
        try:
            with open(self.log_path, "rb") as f:
                return f.read().decode("utf-8", "replace")[-4000:]
        except OSError:
            return ""

    def log_lines(self):
        """The server's JSON log lines so far, parsed (other lines skipped)."""
        out = []
        try:
            with open(self.log_path, "rb") as f:
                for raw in f:
                    try:
                        out.append(json.loads(raw))
                    except ValueError:
                        pass
        except OSError:
            pass
        return out

    def stop(self, sig=signal.SIGTERM, timeout_s=30):
        if self.proc is None:
            return None
        self.proc.send_signal(sig)
        try:
            rc = self.proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            rc = self.proc.wait()
            raise Failure("reach serve did not stop within %d s after %s" % (timeout_s, sig))
        finally:
            self.proc.stdout.close()
            self.log_file.close()
        self.proc = None
        return rc

    def cleanup(self):
        if self.proc is not None:
            self.proc.kill()
            self.proc.wait()
            self.proc.stdout.close()
            self.log_file.close()
            self.proc = None
        if self.own_dir:
            shutil.rmtree(self.var, ignore_errors=True)

    # --- REST ---
    def call(self, method, path, token=None, body=None, raw=None, headers=None, expect=None, schema=None, params=None):
        h = dict(headers or {})
        if token:
            h["Authorization"] = "Bearer " + token
        data = raw
        if body is not None:
            data = json.dumps(body)
            h.setdefault("Content-Type", "application/json")
        r = requests.request(method, self.base + path, data=data, headers=h, params=params, timeout=60)
        if expect is not None:
            ok = r.status_code == expect if isinstance(expect, int) else r.status_code in expect
            check(ok, "%s %s → %d, expected %s: %s" % (method, path, r.status_code, expect, r.text[:500]))
        if r.status_code >= 400 and r.headers.get("Content-Type", "").startswith("application/json"):
            validate("schemas/error.json", r.json(), "%s %s error body" % (method, path))
        check_documented(method, path, r)
        if schema and r.status_code < 300 and r.text:
            validate(schema, r.json(), "%s %s" % (method, path))
        return r

    def ws(self, path, token, subprotocol=True, timeout_s=10):
        url = "ws://127.0.0.1:%d%s" % (self.port, path)
        if subprotocol:
            return websocket.create_connection(url, timeout=timeout_s, subprotocols=["reach.v1", "bearer." + token])
        return websocket.create_connection(url + "?token=" + token, timeout=timeout_s)


def check_documented(method, path, r):
    """Every real response against openapi.yaml: its operation documents the status, and the
    JSON body validates against the schema given there (jsonschema, Draft 2020-12). A probe of
    a path that is no operation (the abuse tests') is left to its own test."""
    path = path.split("?", 1)[0]
    if not (path.startswith("/api/") or path == "/metrics"):
        return
    ctype = r.headers.get("Content-Type", "")
    body = None
    if ctype.startswith("application/json") and r.content:
        try:
            body = r.json()
        except ValueError:
            raise Failure("%s %s answered invalid JSON: %r" % (method, path, r.text[:200]))
    problems = proto_check.response_errors(method, path, r.status_code, ctype, body)
    if problems and problems[0].endswith("is not an operation of openapi.yaml") and r.status_code >= 400:
        return
    if problems:
        raise Failure("the response is not as proto/openapi.yaml documents it:\n  " + "\n  ".join(problems[:5]))


def validate(schema, instance, what):
    try:
        proto_check.validate(schema, instance)
    except Exception as e:  # jsonschema.ValidationError or a missing schema
        raise Failure("%s does not match proto/%s: %s\n%s" % (what, schema, e, json.dumps(instance)[:800]))


def receive_json(ws, timeout_s=10):
    ws.settimeout(timeout_s)
    msg = json.loads(ws.recv())
    validate("ws/server-message.schema.json", msg, "WebSocket message %s" % msg.get("type"))
    return msg


def wait_for(pred, timeout_s, what, poll_s=0.05):
    deadline = time.time() + timeout_s
    while time.time() < deadline:
        v = pred()
        if v:
            return v
        time.sleep(poll_s)
    raise Failure("timed out after %.0f s waiting for %s" % (timeout_s, what))


def run(main):
    """Run a test's main(reach) with the binary from argv; exit 1 with the reason on failure."""
    reach = sys.argv[1]
    try:
        main(reach)
    except Failure as e:
        print("FAIL:", e)
        sys.exit(1)
    print("PASS")
