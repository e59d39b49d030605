#!/usr/bin/python3
"""Checks the wire contract in proto/ and validates messages against it.

Run: /usr/bin/python3 scripts/proto_check.py [--proto DIR]   (exit 0: all checks pass)

Checks: every proto/schemas/*.json and proto/ws/*.schema.json is a valid JSON Schema 2020-12;
every $ref in them and in proto/openapi.yaml resolves; every schema file is reachable from
openapi.yaml or a ws dispatcher; every proto/examples/valid/*.json validates and every
proto/examples/invalid/*.json fails; every OpenAPI operation has an operationId, an explicit
security, x-roles, and the error responses its shape calls for (see check_openapi); every body
schema an operation names and every WebSocket message type has at least one valid example.

Library use (tests import it; Debian's python3-jsonschema 4.10 and python3-yaml):
    sys.path.insert(0, "<repo>/scripts"); import proto_check
    proto_check.validate("schemas/subject.json", body)   # raises jsonschema.ValidationError
    proto_check.errors("ws/server-message.schema.json", msg)  # -> list of messages, [] if valid
Schema paths are relative to proto/ (or absolute) and may end in a #/json/pointer, e.g.
"openapi.yaml#/components/parameters/Limit/schema" for a query parameter's schema.
--self-test breaks copies of proto/ in a temporary directory and checks each break is reported.
"""
import argparse
import json
import pathlib
import sys
import urllib.parse

import jsonschema
import yaml

PROTO = pathlib.Path(__file__).resolve().parent.parent / "proto"
VALIDATOR = jsonschema.Draft202012Validator
HTTP_METHODS = ("get", "put", "post", "delete", "patch", "head", "options", "trace")


def _schema_files(proto):
    return sorted((proto / "schemas").glob("*.json")) + sorted((proto / "ws").glob("*.schema.json"))


_stores = {}


def _store(proto):
    """All schema documents of proto/, keyed by file URI (no network, no disk reads while resolving)."""
    key = str(proto)
    if key not in _stores:
        store = {}
        for f in _schema_files(proto):
            store[f.resolve().as_uri()] = json.loads(f.read_text(encoding="utf-8"))
        _stores[key] = store
    return _stores[key]


def _resolve_path(schema_path, proto):
    p = pathlib.Path(urllib.parse.urldefrag(str(schema_path))[0])
    return (p if p.is_absolute() else proto / p).resolve()


_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml: ~20x faster than pure Python
_loaded = {}


def _load(path):
    """A JSON or YAML document, cached by path and modification time."""
    key = (str(path), path.stat().st_mtime_ns)
    if key not in _loaded:
        text = path.read_text(encoding="utf-8")
        _loaded[key] = yaml.load(text, Loader=_YAML_LOADER) if path.suffix in (".yaml", ".yml") else json.loads(text)
    return _loaded[key]


def _validator(schema_path, proto=PROTO):
    """schema_path: a schema file, optionally with a #/json/pointer into it; openapi.yaml#/... picks
    a schema inside the OpenAPI document (e.g. a query parameter's)."""
    path = _resolve_path(schema_path, proto)
    frag = urllib.parse.urldefrag(str(schema_path))[1]
    store = _store(proto)
    uri = path.as_uri()
    doc = store.get(uri)
    if doc is None:
        doc = _load(path)
    schema = _pointer(doc, frag)
    resolver = jsonschema.RefResolver(base_uri=uri, referrer=doc, store=store)
    return VALIDATOR(schema, resolver=resolver)


def errors(schema_path, instance, proto=PROTO):
    """Every validation error of instance against the schema, as 'at <path>: <message>'; [] when valid."""
    out = []
    for e in sorted(_validator(schema_path, proto).iter_errors(instance), key=lambda e: list(e.absolute_path)):
        where = "/".join(str(p) for p in e.absolute_path) or "(root)"
        out.append(f"at {where}: {e.message}")
    return out


def validate(schema_path, instance, proto=PROTO):
    """Raises jsonschema.ValidationError (the best match) when instance does not validate."""
    v = _validator(schema_path, proto)
    err = jsonschema.exceptions.best_match(v.iter_errors(instance))
    if err is not None:
        raise err


# ------------------------------------------------------------------------------------------
_operations = {}


def _openapi_operations(proto=PROTO):
    """[(method, compiled path regex, template, operation)] of openapi.yaml, the API prefix
    (servers[0].url's path) included; the WebSocket upgrades are left out."""
    import re
    key = str(proto)
    if key not in _operations:
        doc = yaml.safe_load((proto / "openapi.yaml").read_text(encoding="utf-8"))
        prefix = urllib.parse.urlparse(doc.get("servers", [{}])[0].get("url", "")).path.rstrip("/")
        ops = []
        for template, item in doc.get("paths", {}).items():
            full = template if template.startswith("/ws/") or template == "/metrics" else prefix + template
            rx = re.compile("^" + re.sub(r"\\{[^/]+\\}", "[^/]+", re.escape(full)) + "$")
            for method in HTTP_METHODS:
                if method in item:
                    ops.append((method.upper(), rx, template, item[method]))
        _operations[key] = ops
    return _operations[key]


def response_errors(method, path, status, content_type, body, proto=PROTO):
    """Checks a real response against the OpenAPI document: the operation (method and path)
    must exist, must document the status, and a JSON body must validate against the schema the
    document gives for it. Returns a list of problems ([] = as documented)."""
    ops = [op for op in _openapi_operations(proto) if op[0] == method and op[1].match(path)]
    if not ops:
        return ["%s %s is not an operation of openapi.yaml" % (method, path)]
    _, _, template, op = ops[0]
    responses = op.get("responses", {})
    spec = responses.get(str(status))
    if spec is None:
        return ["%s %s (%s) answered %d, which the operation does not document (%s)" % (
            method, path, template, status, ", ".join(sorted(responses)))]
    if "$ref" in spec:
        spec = _pointer(yaml.safe_load((proto / "openapi.yaml").read_text(encoding="utf-8")), spec["$ref"].split("#", 1)[1])
    json_schema = spec.get("content", {}).get("application/json", {}).get("schema")
    if json_schema is None or not content_type.startswith("application/json"):
        return []
    ref = json_schema.get("$ref")
    if ref is None:
        return []
    return ["%s %s -> %d: %s" % (method, path, status, e) for e in errors(ref, body, proto)]


def _walk_refs(node, where=""):
    """Yields (json-pointer-ish location, ref) of every $ref in a document."""
    if isinstance(node, dict):
        for k, v in node.items():
            if k == "$ref" and isinstance(v, str):
                yield where or "/", v
            else:
                yield from _walk_refs(v, f"{where}/{k}")
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _walk_refs(v, f"{where}/{i}")


def _pointer(doc, fragment):
    node = doc
    if not fragment:
        return node
    if not fragment.startswith("/"):
        raise KeyError(f"fragment {fragment!r} is not a JSON pointer")
    for part in fragment[1:].split("/"):
        part = urllib.parse.unquote(part).replace("~1", "/").replace("~0", "~")
        if isinstance(node, list):
            node = node[int(part)]
        elif isinstance(node, dict) and part in node:
            node = node[part]
        else:
            raise KeyError(f"no {part!r}")
    return node


def _resolve_ref(base_file, ref, docs):
    """Returns (file, target) of ref seen from base_file; raises KeyError/OSError when it does not resolve."""
    url, frag = urllib.parse.urldefrag(ref)
    target_file = base_file if not url else (base_file.parent / url).resolve()
    if target_file not in docs:
        if not target_file.exists():
            raise OSError(f"{target_file} does not exist")
        docs[target_file] = json.loads(target_file.read_text(encoding="utf-8"))
    return target_file, _pointer(docs[target_file], frag)


class Checker:
    def __init__(self, proto):
        self.proto = proto
        self.problems = []
        self.counts = {}

    def fail(self, msg):
        self.problems.append(msg)

    def rel(self, p):
        try:
            return str(pathlib.Path(p).relative_to(self.proto))
        except ValueError:
            return str(p)

    NOT_JSON = object()

    def read_json(self, f):
        """The file's JSON, or NOT_JSON with the problem noted."""
        try:
            return json.loads(f.read_text(encoding="utf-8"))
        except ValueError as e:
            self.fail(f"{self.rel(f)}: not JSON: {e}")
            return self.NOT_JSON

    def check_schemas(self):
        files = _schema_files(self.proto)
        self.counts["schemas"] = len(files)
        docs = {}
        for f in files:
            doc = self.read_json(f)
            if doc is self.NOT_JSON:
                continue
            docs[f.resolve()] = doc
            if doc.get("$schema") != "https://json-schema.org/draft/2020-12/schema":
                self.fail(f"{self.rel(f)}: $schema is not the 2020-12 meta-schema")
            try:
                VALIDATOR.check_schema(doc)
            except jsonschema.exceptions.SchemaError as e:
                self.fail(f"{self.rel(f)}: invalid schema: {e.message}")
        self.docs = docs
        self.reached = set()
        n = 0
        for f, doc in list(docs.items()):
            for where, ref in _walk_refs(doc):
                n += 1
                try:
                    target_file, _ = _resolve_ref(f, ref, docs)
                    self.reached.add(target_file)
                except (KeyError, OSError, ValueError, IndexError) as e:
                    self.fail(f"{self.rel(f)}{where}: $ref {ref!r} does not resolve: {e}")
        self.counts["schema $refs"] = n

    def check_examples(self):
        self.covered, self.covered_types = set(), set()
        for kind in ("valid", "invalid"):
            files = sorted((self.proto / "examples" / kind).glob("*.json"))
            self.counts[f"{kind} examples"] = len(files)
            for f in files:
                ex = self.read_json(f)
                if ex is self.NOT_JSON:
                    continue
                if not isinstance(ex, dict) or set(ex) != {"schema", "message", "why"} or not ex.get("why"):
                    self.fail(f"{self.rel(f)}: must be exactly {{schema, message, why}} with a non-empty why")
                    continue
                sp = _resolve_path(ex["schema"], self.proto)
                if not sp.exists():
                    self.fail(f"{self.rel(f)}: schema {ex['schema']} does not exist")
                    continue
                try:
                    errs = errors(ex["schema"], ex["message"], self.proto)
                except Exception as e:  # a broken schema (bad $ref, unknown type) must be a finding, not a crash
                    self.fail(f"{self.rel(f)}: cannot validate against {ex['schema']}: {e}")
                    continue
                if kind == "valid" and not errs:
                    self.covered.add(sp)
                    if isinstance(ex["message"], dict) and sp.parent == (self.proto / "ws").resolve():
                        self.covered_types.add(ex["message"].get("type"))
                if kind == "valid" and errs:
                    self.fail(f"{self.rel(f)}: should validate against {ex['schema']} but: {'; '.join(errs)}")
                if kind == "invalid" and not errs:
                    self.fail(f"{self.rel(f)}: should fail {ex['schema']} ({ex['why']}) but validates")

    # --------------------------------------------------------------------------------------
    def _deref(self, node):
        """Follows an OpenAPI-internal #/components/... $ref (one level is all openapi.yaml uses)."""
        while isinstance(node, dict) and isinstance(node.get("$ref"), str) and node["$ref"].startswith("#/"):
            node = _pointer(self.api, node["$ref"][1:])
        return node

    def check_openapi(self):
        f = self.proto / "openapi.yaml"
        try:
            api = yaml.load(f.read_text(encoding="utf-8"), Loader=_YAML_LOADER)
        except (OSError, yaml.YAMLError) as e:
            self.fail(f"openapi.yaml: does not parse: {e}")
            self.api = None
            return
        self.api = api
        if not str(api.get("openapi", "")).startswith("3.1"):
            self.fail("openapi.yaml: openapi must be 3.1.x")
        schemes = set((api.get("components") or {}).get("securitySchemes", {}))
        docs = {f.resolve(): api}
        n = 0
        for where, ref in _walk_refs(api):
            n += 1
            try:
                target_file, _ = _resolve_ref(f.resolve(), ref, docs)
                if target_file != f.resolve():
                    self.reached.add(target_file)
            except (KeyError, OSError, ValueError, IndexError) as e:
                self.fail(f"openapi.yaml{where}: $ref {ref!r} does not resolve: {e}")
        self.counts["openapi $refs"] = n
        op_ids = set()
        n_ops = 0
        error_ref = (self.proto / "schemas" / "error.json").resolve()
        for path, item in (api.get("paths") or {}).items():
            path_params = {seg[1:-1] for seg in path.split("/") if seg.startswith("{") and seg.endswith("}")}
            common_params = [self._deref(p) for p in item.get("parameters", [])]
            for method in HTTP_METHODS:
                op = item.get(method)
                if op is None:
                    continue
                n_ops += 1
                name = f"{method.upper()} {path}"
                oid = op.get("operationId")
                if not oid:
                    self.fail(f"{name}: no operationId")
                elif oid in op_ids:
                    self.fail(f"{name}: duplicate operationId {oid}")
                op_ids.add(oid)
                if "security" not in op:
                    self.fail(f"{name}: no explicit security")
                    continue
                sec = op["security"]
                for req in sec:
                    for s in req:
                        if s not in schemes:
                            self.fail(f"{name}: unknown security scheme {s}")
                public = sec == [] or sec == [{}]
                if public and not op.get("x-public"):
                    self.fail(f"{name}: security is empty but the operation is not marked x-public")
                params = common_params + [self._deref(p) for p in op.get("parameters", [])]
                declared = {p.get("name") for p in params if p.get("in") == "path"}
                if declared != path_params:
                    self.fail(f"{name}: path parameters {sorted(declared)} do not match the template {sorted(path_params)}")
                has_query = any(p.get("in") == "query" for p in params)
                responses = {str(k): self._deref(v) for k, v in (op.get("responses") or {}).items()}
                if not any(k.startswith("2") or k == "101" for k in responses):
                    self.fail(f"{name}: no success response")
                need = set()
                if not public:
                    need |= {"401", "403", "429"}
                    roles = op.get("x-roles")
                    if not roles or not set(roles) <= {"admin", "operator", "supervisor"}:
                        self.fail(f"{name}: x-roles must list the roles allowed (admin, operator, supervisor)")
                if path_params:
                    need.add("404")
                if has_query or "requestBody" in op:
                    need.add("400")
                if "requestBody" in op:
                    need |= {"413", "415"}
                for code in sorted(need - set(responses)):
                    self.fail(f"{name}: error response {code} is not documented")
                for code, resp in responses.items():
                    if code[0] in "2" and code != "204" and not resp.get("content"):
                        self.fail(f"{name}: {code} has no content")
                    for mt, media in (resp.get("content") or {}).items():
                        schema = media.get("schema") or {}
                        if mt == "application/json" and "$ref" not in schema:
                            self.fail(f"{name}: {code} {mt} schema must be a $ref to proto/schemas")
                    if code[0] in "45":
                        media = (resp.get("content") or {}).get("application/json", {})
                        ref = (media.get("schema") or {}).get("$ref", "")
                        url = urllib.parse.urldefrag(ref)[0]
                        if not url or (f.parent / url).resolve() != error_ref:
                            self.fail(f"{name}: {code} must have an application/json body of schemas/error.json")
        self.counts["operations"] = n_ops

    def check_reachability(self):
        if getattr(self, "api", None) is None:
            return  # openapi.yaml did not parse: already reported
        for f in self.docs:
            if f not in self.reached and f.name not in ("server-message.schema.json", "client-message.schema.json"):
                self.fail(f"{self.rel(f)}: not referenced from openapi.yaml, a dispatcher or another schema")

    def check_coverage(self):
        """Every body schema an operation names, and every WebSocket message type, has a valid example."""
        if getattr(self, "api", None) is None:
            return
        api_file = (self.proto / "openapi.yaml").resolve()
        bodies = set()
        for _, ref in _walk_refs(self.api.get("paths") or {}):
            url = urllib.parse.urldefrag(ref)[0]
            if url:
                bodies.add((api_file.parent / url).resolve())
        for _, ref in _walk_refs((self.api.get("components") or {}).get("responses") or {}):
            url = urllib.parse.urldefrag(ref)[0]
            if url:
                bodies.add((api_file.parent / url).resolve())
        bodies.discard((self.proto / "schemas" / "common.json").resolve())  # parameter schemas only
        for f in sorted(bodies - self.covered):
            self.fail(f"{self.rel(f)}: no valid example uses it")
        for name in ("server-message.schema.json", "client-message.schema.json"):
            d = self.docs.get((self.proto / "ws" / name).resolve())
            types = ((d or {}).get("properties", {}).get("type", {}) or {}).get("enum", [])
            for t in types:
                if t not in self.covered_types:
                    self.fail(f"ws/{name}: no valid example of type {t!r}")

    def run(self):
        self.check_schemas()
        self.check_openapi()
        self.check_reachability()
        self.check_examples()
        self.check_coverage()
        return not self.problems


def _mutations():
    """(name, function(dir), substring the checker must report) - each breaks a copy of proto/ once."""
    def edit(rel, fn):
        def apply(d):
            f = d / rel
            f.write_text(fn(f.read_text(encoding="utf-8")), encoding="utf-8")
        return apply

    def new_example(kind, schema, message):
        def apply(d):
            (d / "examples" / kind / "zz-mutant.json").write_text(
                json.dumps({"schema": schema, "message": message, "why": "mutant"}), encoding="utf-8")
        return apply
    return [
        ("dangling $ref in a schema", edit("schemas/subject.json", lambda t: t.replace('common.json#/$defs/id"', 'common.json#/$defs/nope"', 1)),
         "does not resolve"),
        ("dangling $ref in openapi", edit("openapi.yaml", lambda t: t.replace("'schemas/me.json'", "'schemas/missing.json'", 1)),
         "does not resolve"),
        ("invalid schema", edit("ws/ping.schema.json", lambda t: t.replace('"type": "object"', '"type": "objekt"', 1)), "invalid schema"),
        ("operation without operationId", edit("openapi.yaml", lambda t: t.replace("      operationId: getMe\n", "", 1)), "no operationId"),
        ("operation without security", edit("openapi.yaml", lambda t: t.replace(
            "security: [{bearer: []}]\n      x-roles: [admin]\n      requestBody", "x-roles: [admin]\n      requestBody", 1)), "no explicit security"),
        ("missing 401", edit("openapi.yaml", lambda t: t.replace(
            "      responses:\n        '204': {description: Revoked.}\n        '401': {$ref: '#/components/responses/Unauthorized'}\n",
            "      responses:\n        '204': {description: Revoked.}\n", 1)), "error response 401"),
        ("error response without error.json", edit("openapi.yaml", lambda t: t.replace(
            "    TooLarge:\n      description: '`http.body_too_large`.'\n      content:\n        application/json:\n          schema: {$ref: 'schemas/error.json'}",
            "    TooLarge:\n      description: '`http.body_too_large`.'\n      content:\n        application/json:\n          schema: {$ref: 'schemas/health.json'}", 1)),
         "schemas/error.json"),
        ("valid example that fails", new_example("valid", "ws/client-message.schema.json", {"type": "gaze", "stimulus": 9}), "should validate"),
        ("invalid example that validates", new_example("invalid", "ws/client-message.schema.json", {"type": "ping"}), "but validates"),
        ("message type without an example", lambda d: (d / "examples" / "valid" / "ws-pong.json").unlink(), "no valid example of type 'pong'"),
        ("unreferenced schema", lambda d: (d / "schemas" / "orphan.json").write_text(
            '{"$schema": "https://json-schema.org/draft/2020-12/schema", "type": "object"}', encoding="utf-8"), "not referenced"),
    ]


def self_test():
    """The checker passes on proto/ and fails, with the expected message, on each mutated copy."""
    import shutil
    import tempfile
    ok = True
    if not Checker(PROTO).run():
        print("proto_check self-test: FAIL the real proto/ does not pass")
        ok = False
    for name, mutate, expect in _mutations():
        with tempfile.TemporaryDirectory() as tmp:
            d = pathlib.Path(tmp) / "proto"
            shutil.copytree(PROTO, d, ignore=shutil.ignore_patterns("node_modules"))
            before = {f: f.read_bytes() for f in d.rglob("*") if f.is_file()}
            mutate(d)
            after = {f: f.read_bytes() for f in d.rglob("*") if f.is_file()}
            if before == after:
                print(f"proto_check self-test: FAIL mutation '{name}' changed nothing (stale pattern)")
                ok = False
                continue
            c = Checker(d)
            passed = c.run()
            if passed or not any(expect in p for p in c.problems):
                print(f"proto_check self-test: FAIL '{name}' not detected (problems: {c.problems[:3]})")
                ok = False
            else:
                print(f"proto_check self-test: ok   '{name}' detected")
    return ok


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--proto", type=pathlib.Path, default=PROTO, help="the proto directory (default: the repo's)")
    ap.add_argument("--self-test", action="store_true", help="check that the checker detects broken copies of proto/")
    args = ap.parse_args(argv)
    if args.self_test:
        return 0 if self_test() else 1
    c = Checker(args.proto.resolve())
    ok = c.run()
    for p in c.problems:
        print(f"proto_check: FAIL {p}")
    print("proto_check: " + ", ".join(f"{v} {k}" for k, v in c.counts.items()) +
          (" - all checks pass" if ok else f" - {len(c.problems)} problem(s)"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
