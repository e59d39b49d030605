# Redocly CLI settings for scripts/lint-openapi (which runs `redocly lint ../openapi.yaml` here).
# The ruleset is Redocly's built-in `recommended` one, named here so that it does not depend on
# the CLI's default; no rule is switched off. Telemetry off: the linter sends nothing anywhere
# (CI and the developers' machines reach only the package registries).
extends:
  - recommended
telemetry: off
