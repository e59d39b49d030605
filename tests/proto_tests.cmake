# The wire contract (proto/): schemas valid 2020-12, every $ref resolves, examples validate or
# fail as they say, every OpenAPI operation documents operationId, security and its errors.
# Debian's python3-jsonschema (4.10) and python3-yaml, hence /usr/bin/python3 and not whatever
# python3 comes first on PATH (a venv may lack them). Without them the tests fail, never skip.
add_test(NAME proto.contract
  COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/proto_check.py)
set_tests_properties(proto.contract PROPERTIES LABELS "unit")
# The checker itself: each deliberately broken copy of proto/ must be reported.
add_test(NAME proto.checker_detects_breaks
  COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/proto_check.py --self-test)
set_tests_properties(proto.checker_detects_breaks PROPERTIES LABELS "unit")
# A standard OpenAPI linter on the contract: Redocly CLI's recommended rules (proto/lint/), zero
# errors allowed (warnings are printed). scripts/lint-openapi runs `npm ci` in proto/lint only
# when node_modules is missing or older than package-lock.json, then works offline; without
# node/npm it fails and says which is missing (never skips).
add_test(NAME proto.openapi_lint
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/lint-openapi)
set_tests_properties(proto.openapi_lint PROPERTIES LABELS "unit" TIMEOUT 300)
