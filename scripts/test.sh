#!/usr/bin/env bash
# The whole test suite: installs uamkit with its test extras into .venv, then runs
# Rust formatting, lints and tests, Python lints and type checks, pytest, and mutation
# testing of the Rust lines the commit under test changed (within a budget; TESTING.md).
set -euo pipefail
cd "$(dirname "$0")/.."
echo "== install (.venv, pip install .[test])"
bash scripts/install.sh --test
echo "== cargo fmt --check"
cargo fmt --all -- --check
echo "== cargo clippy -D warnings"
cargo clippy --workspace --all-targets --locked -- -D warnings
echo "== cargo test"
cargo test --workspace --locked
echo "== cargo build uamkit-core without default features (what the FMU links)"
cargo build -p uamkit-core --no-default-features --locked
echo "== cargo build uamkit-core with serde only (the derives without scenarios)"
cargo build -p uamkit-core --no-default-features --features serde --locked
echo "== ruff"
.venv/bin/ruff check python tests benchmarks examples
.venv/bin/ruff format --check python tests benchmarks examples
echo "== mypy"
.venv/bin/mypy
echo "== stubtest (python/uamkit/_core.pyi against the compiled module)"
.venv/bin/python -m mypy.stubtest uamkit._core
echo "== pytest"
.venv/bin/python -m pytest -q
echo "== mutation testing of the Rust code this commit changed (scripts/mutants-ci.sh)"
bash scripts/mutants-ci.sh
