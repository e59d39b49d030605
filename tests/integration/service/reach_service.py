"""Drive a real `reach serve` on loopback for the headless tests and the service benchmarks:
start it on a free port with its own database, talk REST (requests) and WebSocket
(websocket-client), validate against the contract in proto/ (scripts/proto_check.py), stop it
with a signal. `with Server(reach) as srv:` owns the process; its methods do the set-up steps
the tests share (tokens, subjects, calibrations, waiting for a state)."""
import contextlib
import glob
import json
import os
import shlex
import shutil
import signal
import sqlite3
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


# The states of a session that has not ended yet.
LIVE = ("created", "running", "paused")


class Server:
    """One `reach serve` process and its var directory (database, log, recordings): a fresh one,
    removed at cleanup, unless var_dir names one the caller owns."""

    def __init__(self, reach, var_dir=None, extra_args=(), env=None, log_format="json", admin=None):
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
        # A server joining a database another server bootstrapped makes no admin token: the
        # caller passes the first server's.
        self.given_admin = admin

    def start(self, timeout_s=30):
        """Starts the process (again, after stop() or kill(): the same var directory, database
        and admin token) and waits until it serves."""
        self.port = self.admin = None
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
            if self.port and (self.given_admin or self.admin or os.path.exists(os.path.join(self.var, "admin.token"))):
                break
        check(self.port, "the server printed no port")
        if self.given_admin:
            self.admin = self.given_admin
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

    def kill(self):
        """SIGKILL, as a crash: nothing of the shutdown runs."""
        return self.stop(signal.SIGKILL)

    def memory_kib(self, field="VmRSS"):
        """A memory figure of the process from /proc/<pid>/status (VmRSS, VmHWM), in KiB."""
        with open("/proc/%d/status" % self.proc.pid) as f:
            for line in f:
                if line.startswith(field + ":"):
                    return int(line.split()[1])
        raise Failure("no %s for process %d" % (field, self.proc.pid))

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

    # --- the set-up steps the tests share ---
    def token(self, token, role, label, schema=None):
        """A new token of `role`, made with `token` (an admin's): its secret."""
        return self.call("POST", "/api/v1/tokens", token, {"role": role, "label": label}, expect=201,
                         schema=schema).json()["token"]

    def create_subject(self, token, code, schema=None, **fields):
        return self.call("POST", "/api/v1/subjects", token, dict(code=code, **fields), expect=201, schema=schema).json()

    def start_calibration(self, token, subject_id, seed, expect=202, **body):
        """POST a calibration on virtual subject `seed` (pace fast unless `body` says otherwise)."""
        return self.call("POST", "/api/v1/subjects/%d/calibrations" % subject_id, token,
                         dict({"source": {"kind": "virtual", "subject_seed": seed}, "pace": "fast"}, **body),
                         expect=expect).json()

    def wait_ended(self, path, token, key="state", running=LIVE, timeout_s=120, what=None, **call):
        """GETs `path` until its `key` is none of `running`; that body."""
        def ended():
            x = self.call("GET", path, token, **call).json()
            return x if x[key] not in running else None
        return wait_for(ended, timeout_s, what or path)

    def wait_calibration(self, token, calibration_id, timeout_s=120, **call):
        """The calibration once it no longer runs (done or failed)."""
        return self.wait_ended("/api/v1/calibrations/%d" % calibration_id, token, key="status", running=("running",),
                               timeout_s=timeout_s, what="calibration %d" % calibration_id, **call)

    def calibrate(self, token, subject_id, seed, timeout_s=120, **call):
        """A fast calibration on virtual subject `seed`, waited for and checked done."""
        cal = self.start_calibration(token, subject_id, seed)
        done = self.wait_calibration(token, cal["id"], timeout_s, **call)
        check(done["status"] == "done", "calibration %d ended %s: %s" % (cal["id"], done["status"], done.get("error")))
        return done

    def calibrated_subject(self, token, code, seed, timeout_s=120, **call):
        """A new subject with an active model from a fast calibration: (subject, calibration)."""
        subject = self.create_subject(token, code)
        return subject, self.calibrate(token, subject["id"], seed, timeout_s, **call)

    def session(self, token, session_id):
        return self.call("GET", "/api/v1/sessions/%d" % session_id, token).json()

    def wait_session_state(self, token, session_id, state, timeout_s, what=None):
        wait_for(lambda: self.session(token, session_id)["state"] == state, timeout_s,
                 what or "session %d %s" % (session_id, state))

    def stored_steps(self, token, session_id):
        """The session's steps as the store has them, {(trial_id, k)}, and the steps its trials'
        metrics count."""
        keys, counted = set(), 0
        for t in self.call("GET", "/api/v1/trials", token, params={"session_id": session_id, "limit": 500}).json()["items"]:
            keys |= {(t["id"], st["k"]) for st in self.call("GET", "/api/v1/trials/%d" % t["id"], token).json()["steps"]}
            counted += (t.get("metrics") or {}).get("n_steps", 0)
        return keys, counted

    def wait_session_end(self, token, session_id, running=LIVE, timeout_s=120, what=None, **call):
        """The session once its state is none of `running`."""
        return self.wait_ended("/api/v1/sessions/%d" % session_id, token, running=running, timeout_s=timeout_s,
                               what=what or "session %d" % session_id, **call)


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


def check_db(path):
    """The database file opens with SQLite's integrity and foreign-key checks clean."""
    con = sqlite3.connect(path)
    try:
        check(con.execute("PRAGMA integrity_check").fetchone()[0] == "ok", "integrity_check failed")
        check(con.execute("PRAGMA foreign_key_check").fetchall() == [], "foreign keys broken")
    finally:
        con.close()


def experiment_from_db(reach, db):
    """`reach experiment --from-db`: the study's analysis of what the database holds, as its JSON
    summary and the text of the report.md it writes."""
    out = subprocess.run([reach, "experiment", "--from-db", db, "--out", db + "-report"],
                         capture_output=True, text=True, timeout=120)
    check(out.returncode == 0, "reach experiment --from-db failed: %s" % out.stderr)
    with open(os.path.join(db + "-report", "report.md")) as f:
        return json.loads(out.stdout), f.read()


def _postgresql_state(path):
    """The fields pg_test_server.sh wrote to its state file (url=, base=, or error=)."""
    with open(path) as f:
        return dict(line.rstrip("\n").split("=", 1) for line in f if "=" in line)


def _create_database(admin_url, name):
    """CREATE DATABASE name on the server of admin_url: the new database's URL."""
    r = subprocess.run(["psql", admin_url, "-v", "ON_ERROR_STOP=1", "-q", "-c", "CREATE DATABASE %s" % name],
                       capture_output=True, text=True)
    check(r.returncode == 0, "CREATE DATABASE %s: %s" % (name, r.stderr))
    slash = admin_url.index("/", admin_url.index("://") + 3)
    q = admin_url.find("?", slash)
    return admin_url[:slash + 1] + name + ("" if q < 0 else admin_url[q:])


def fresh_postgresql_database(prefix):
    """A new, empty database on the PostgreSQL server of the tests' fixture
    (tests/support/pg_test_server.sh, its state file in REACH_TEST_PG_STATE): its URL."""
    state = os.environ.get("REACH_TEST_PG_STATE", "")
    check(state and os.path.exists(state), "no PostgreSQL server: REACH_TEST_PG_STATE=%r (the fixture "
          "db.postgresql_server_start starts one)" % state)
    fields = _postgresql_state(state)
    check("url" in fields, "the PostgreSQL fixture did not start: %s" % fields.get("error", fields))
    return _create_database(fields["url"], "%s_%d" % (prefix, os.getpid()))


def station(reach, parent_dir, name, db, admin=None, extra_args=()):
    """A server named `name` (--server-id) among several on database `db`, its var directory
    parent_dir/name; the realtime pauses for an absent operator or stimulus page off. admin:
    the token of the server that bootstrapped the database (none for the first)."""
    var = os.path.join(parent_dir, name)
    os.makedirs(var)
    srv = Server(reach, var_dir=var, admin=admin, extra_args=[
        "--var", var, "--server-id", name, "--operator-absent-s", "0", "--stimulus-timeout-s", "0"] + list(extra_args))
    srv.db = db
    return srv


class PrivatePostgreSQL:
    """A PostgreSQL server of the caller's own (tests/support/pg_test_server.sh), with a database
    "reach" on it (self.url), for a test or benchmark that stops, starts or restarts it: the
    fixture's server, which other tests use at the same time, is left alone. durable: fsync on."""

    SCRIPT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "support", "pg_test_server.sh")

    def __init__(self, durable=False):
        self.durable = durable
        self.state = tempfile.mktemp(prefix="reach-private-pg-", suffix=".state")

    def __enter__(self):
        env = dict(os.environ, REACH_PG_DURABLE="1" if self.durable else "0")
        r = subprocess.run(["bash", self.SCRIPT, "start", self.state, str(os.getpid())], capture_output=True, text=True,
                           env=env)
        fields = _postgresql_state(self.state) if os.path.exists(self.state) else {}
        check(r.returncode == 0 and "url" in fields, "no PostgreSQL server: %s" % (fields.get("error") or r.stderr.strip()))
        self.base = fields["base"]
        self.url = _create_database(fields["url"], "reach")
        with open(os.path.join(self.base, "data", "postmaster.opts")) as f:
            self.options = shlex.split(f.read())[1:]  # the server's command line, without the binary
        return self

    def __exit__(self, *exc):
        subprocess.run(["bash", self.SCRIPT, "stop", self.state], capture_output=True)
        return False

    def _pg_ctl(self, *args):
        # The newest installed server, as pg_test_server.sh picks it.
        bindir = max(glob.glob("/usr/lib/postgresql/*/bin"), key=lambda d: int(d.split("/")[-2].split(".")[0]))
        as_server = ["runuser", "-u", "postgres", "--"] if os.getuid() == 0 else []
        r = subprocess.run(as_server + [os.path.join(bindir, "pg_ctl"), "-D", os.path.join(self.base, "data"), "-w"]
                           + list(args), capture_output=True, text=True)
        check(r.returncode == 0, "pg_ctl %s: %s" % (" ".join(args), r.stderr or r.stdout))

    def stop_server(self):
        """Every connection is cut and the socket goes: the database is away."""
        self._pg_ctl("-m", "fast", "stop")

    def start_server(self):
        self._pg_ctl("-l", os.path.join(self.base, "server.log"), "-o", shlex.join(self.options), "start")

    def restart_server(self):
        self._pg_ctl("-l", os.path.join(self.base, "server.log"), "-m", "fast", "restart")


@contextlib.contextmanager
def scratch_dir(prefix):
    """A temporary directory, removed with all it holds when the block ends."""
    path = tempfile.mkdtemp(prefix=prefix)
    try:
        yield path
    finally:
        shutil.rmtree(path, ignore_errors=True)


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
