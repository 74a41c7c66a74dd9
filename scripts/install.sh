#!/usr/bin/env bash
# Creates .venv (if missing) and installs uamkit into it from this checkout, with the
# test extras when called with --test. Builds the Rust extension (release) via maturin.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
extras=""
[ "${1:-}" = "--test" ] && extras="[test]"
.venv/bin/python -m pip install -q --upgrade "pip>=23" >/dev/null
# The package's build backend (scripts/uamkit_build_backend.py) builds the FMU library
# (uamkit-fmu cdylib) and puts it into the wheel next to the extension.
.venv/bin/python -m pip install -q ".${extras}"
