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
# The FMU library (uamkit-fmu cdylib) ships inside the package: build it and copy it to
# python/uamkit/_fmu/ before the wheel is built (pyproject's [tool.maturin] include).
cargo build --release --locked -p uamkit-fmu
mkdir -p python/uamkit/_fmu
cp target/release/libuamkit_fmu.so python/uamkit/_fmu/libuamkit_fmu.so
.venv/bin/python -m pip install -q ".${extras}"
