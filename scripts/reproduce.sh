#!/usr/bin/env bash
# Installs uamkit into .venv and reproduces the paper: figures, tables and report.md
# into the folder given (default: out/).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install.sh
exec .venv/bin/uamkit reproduce --out "${1:-out}"
