"""Every route refuses a missing token with 401 (except /health), a supervisor's writes get
403, and bad input gets the documented error while the server stays up and no data changes.
The routes come from proto/openapi.yaml, so a new route is covered by itself."""
import json
import os
import re

import yaml

from reach_service import SOURCE_DIR, Server, check, run


def openapi_operations():
    with open(os.path.join(SOURCE_DIR, "proto", "openapi.yaml")) as f:
        spec = yaml.safe_load(f)
    default_base = spec["servers"][0]["url"].rstrip("/")
    for path, item in spec["paths"].items():
        base = item["servers"][0]["url"].rstrip("/") if "servers" in item else default_base
        for method, op in item.items():
            if method in ("get", "post", "patch", "delete", "put"):
                op = dict(op)
                if "servers" in op:
                    base = op["servers"][0]["url"].rstrip("/")
                yield method.upper(), base + path, op


def concrete(path, ids):
    return re.sub(r"\{(\w+)\}", lambda m: str(ids.get(m.group(1), 1)), path)


def snapshot(srv, token):
    """What the store holds, through the API: the test checks bad requests change none of it."""
    out = {}
    for p in ("/api/v1/subjects", "/api/v1/sessions", "/api/v1/trials", "/api/v1/tokens"):
        out[p] = srv.call("GET", p, token, params={"limit": 500}, expect=200).json()["items"]
    return json.dumps(out, sort_keys=True)


def main(reach):
    # Failed authentications are limited per address (tested at the end with a server of its own).
    with Server(reach, extra_args=["--auth-failures-per-minute", "10000"]) as srv:
        admin = srv.admin
        sup = srv.token(admin, "supervisor", "remote")
        op = srv.token(admin, "operator", "op")
        subj = srv.create_subject(op, "S01")
        ids = {"subject_id": subj["id"], "session_id": 1, "trial_id": 1, "model_id": 1, "recording_id": 1,
               "calibration_id": 1, "token_id": 1}

        # No token → 401 on every route of the contract but /health; a bad token too.
        n = 0
        for method, path, op_spec in openapi_operations():
            if path.startswith("/ws/") or "/ws/" in path:
                continue
            url = concrete(path, ids)
            r = srv.call(method, url)
            if path == "/api/v1/health":
                check(r.status_code == 200, "/health needs no token")
                continue
            check(r.status_code == 401 and r.json()["error"]["code"] == "auth.missing_token",
                  "%s %s without a token → %d %s" % (method, url, r.status_code, r.text[:200]))
            r = srv.call(method, url, token="rt.1.not-the-secret")
            check(r.status_code == 401 and r.json()["error"]["code"] == "auth.invalid_token",
                  "%s %s with a bad token → %d" % (method, url, r.status_code))
            # Each role gets exactly what the spec's x-roles give it: supervisors write nothing,
            # operators touch no tokens and no /metrics.
            roles = op_spec.get("x-roles", [])
            # (unknown ids, so an allowed write changes nothing)
            r = srv.call(method, concrete(path, {}).replace("/1", "/999999"), token=op,
                         body={} if method in ("POST", "PATCH") else None)
            if "operator" in roles:
                check(r.status_code != 403, "%s %s: operator refused (%d)" % (method, url, r.status_code))
            else:
                check(r.status_code == 403 and r.json()["error"]["code"] == "auth.forbidden",
                      "%s %s as operator → %d %s" % (method, url, r.status_code, r.text[:200]))
            r = srv.call(method, url, token=sup, body={} if method in ("POST", "PATCH") else None)
            if "supervisor" in roles:
                check(r.status_code != 403, "%s %s: supervisor refused a read (%d)" % (method, url, r.status_code))
            else:
                check(r.status_code == 403 and r.json()["error"]["code"] == "auth.forbidden",
                      "%s %s as supervisor → %d %s" % (method, url, r.status_code, r.text[:200]))
            n += 1
        check(n >= 25, "only %d routes in the contract?" % n)
        print("auth: %d routes refuse no token, a bad token, and the supervisor's writes" % n)

        before = snapshot(srv, admin)
        cases = [
            # (method, path, body or raw, headers, status, code, field)
            ("POST", "/api/v1/subjects", "{not json", {"Content-Type": "application/json"}, 400, "request.malformed_json", None),
            ("POST", "/api/v1/subjects", "[1, 2]", {"Content-Type": "application/json"}, 400, "request.malformed_json", None),
            ("POST", "/api/v1/subjects", '{"code": "S9"}', {"Content-Type": "text/plain"}, 415, "http.unsupported_media_type", None),
            ("POST", "/api/v1/subjects", {"code": 12}, None, 400, "request.invalid_field", "code"),
            ("POST", "/api/v1/subjects", {"code": "S2", "colour": "red"}, None, 400, "request.unknown_field", "colour"),
            ("POST", "/api/v1/subjects", {"notes": "no code"}, None, 400, "request.missing_field", "code"),
            ("POST", "/api/v1/subjects", {"code": "has space"}, None, 400, "request.invalid_field", "code"),
            ("POST", "/api/v1/subjects", {"code": "S01"}, None, 409, "subject.conflict", "code"),
            ("POST", "/api/v1/subjects", "[" * 100000 + "]" * 100000, {"Content-Type": "application/json"}, 400, "request.malformed_json", None),
            ("POST", "/api/v1/subjects", '{"code": "' + "x" * (2 << 20) + '"}', {"Content-Type": "application/json"}, 413, "http.body_too_large", None),
            ("GET", "/api/v1/subjects/999999", None, None, 404, "subject.not_found", None),
            ("GET", "/api/v1/subjects/abc", None, None, 404, "http.not_found", None),
            ("GET", "/api/v1/sessions/424242", None, None, 404, "session.not_found", None),
            ("GET", "/api/v1/trials?limit=0", None, None, 400, "request.invalid_field", "limit"),
            ("GET", "/api/v1/trials?limit=-3", None, None, 400, "request.invalid_field", "limit"),
            ("GET", "/api/v1/trials?method=fastest", None, None, 400, "request.invalid_field", "method"),
            ("GET", "/api/v1/trials?colour=red", None, None, 400, "request.unknown_field", "colour"),
            ("DELETE", "/api/v1/nowhere", None, None, 404, "http.not_found", None),
            ("PUT", "/api/v1/subjects", None, None, 405, "http.method_not_allowed", None),
            ("POST", "/api/v1/sessions", {"subject_id": subj["id"], "method": "proposed", "task": "single",
                                          "source": {"kind": "virtual"}}, None, 422, "model.none", None),
            ("POST", "/api/v1/sessions", {"subject_id": subj["id"], "method": "teleport", "task": "single",
                                          "source": {"kind": "virtual"}}, None, 400, "request.invalid_field", "method"),
            ("POST", "/api/v1/sessions", {"subject_id": subj["id"], "method": "dv", "task": "single",
                                          "source": {"kind": "virtual", "seed": 3}}, None, 400, "request.unknown_field", "source.seed"),
            ("POST", "/api/v1/sessions", {"subject_id": 777, "method": "dv", "task": "single",
                                          "source": {"kind": "virtual"}}, None, 404, "subject.not_found", "subject_id"),
            ("POST", "/api/v1/subjects/%d/calibrations" % subj["id"], {"source": {"kind": "virtual", "subject_seed": 1}, "window_s": 9},
             None, 400, "request.invalid_field", "window_s"),
            ("POST", "/api/v1/subjects/%d/calibrations" % subj["id"], {"source": {"kind": "virtual", "subject_seed": 1}, "epoch_filter": "acausal"},
             None, 400, "request.invalid_field", "epoch_filter"),
            ("POST", "/api/v1/subjects/%d/calibrations" % subj["id"], {"source": {"kind": "stream"}}, None, 409, "stream.busy", "source.kind"),
            ("POST", "/api/v1/subjects/%d/calibrations" % subj["id"], {"source": {"kind": "stream"}, "pace": "fast"}, None, 422, "request.impossible", "pace"),
            ("POST", "/api/v1/sessions/1/start", None, None, 404, "session.not_found", None),
            ("POST", "/api/v1/tokens", {"role": "root"}, None, 400, "request.invalid_field", "role"),
        ]
        for method, path, body, headers, status, code, field in cases:
            raw = body if isinstance(body, str) else None
            js = body if not isinstance(body, str) else None
            r = srv.call(method, path, admin, body=js, raw=raw, headers=headers)
            check(r.status_code == status, "%s %s → %d, expected %d: %s" % (method, path[:60], r.status_code, status, r.text[:300]))
            err = r.json()["error"]
            check(err["code"] == code, "%s %s → code %s, expected %s" % (method, path[:60], err["code"], code))
            if field:
                check(err["field"] == field, "%s %s → field %s, expected %s" % (method, path[:60], err["field"], field))
        check(snapshot(srv, admin) == before, "a refused request changed the data")
        check(srv.call("GET", "/api/v1/health").status_code == 200, "the server is not up after the bad input")
        print("bad input: %d cases answered as documented; nothing changed" % len(cases))

        # CORS is closed: no Access-Control-Allow-Origin, a preflight is not answered as allowed.
        r = srv.call("GET", "/api/v1/subjects", admin, headers={"Origin": "http://evil.example"})
        check("Access-Control-Allow-Origin" not in r.headers, "CORS header sent: %s" % r.headers)
        r = srv.call("OPTIONS", "/api/v1/subjects", headers={"Origin": "http://evil.example",
                                                             "Access-Control-Request-Method": "POST"})
        check(r.status_code in (401, 404, 405) and "Access-Control-Allow-Origin" not in r.headers,
              "preflight → %d %s" % (r.status_code, r.headers))
        check(srv.stop() == 0, "exit code")
        # No token ever reaches the log (the admin token was printed once on stdout, not logged).
        log = srv.log()
        for t in (admin, sup, op):
            check(t.split(".")[-1] not in log, "a token's secret is in the server log")

    # Failed authentications are rate limited per address; a valid token still passes.
    with Server(reach, extra_args=["--auth-failures-per-minute", "5"]) as lim:
        codes = [lim.call("GET", "/api/v1/subjects", token="rt.9.wrong").status_code for _ in range(8)]
        check(codes[:5] == [401] * 5 and codes[5:] == [429] * 3, "bad tokens: %s" % codes)
        check(lim.call("GET", "/api/v1/subjects", token=lim.admin).status_code == 200, "a valid token was rate limited")
        print("rate limit: 5 failures answered 401, then 429; the valid token passes")
        check(lim.stop() == 0, "exit code")


if __name__ == "__main__":
    run(main)
