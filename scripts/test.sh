#!/usr/bin/env bash
# Run every test: the Rust workspace, then the Python suite against the installed package.
# Installs the package with its test extras first if they are missing.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON="${PYTHON:-python3}"

if ! "$PYTHON" -c "import pytest, scipy, hypothesis, gymnasium, ray, safeplan._core" 2>/dev/null; then
  echo "==> installing safeplan with its test extras (pip install -e '.[test]')"
  "$PYTHON" -m pip install -e '.[test]'
fi

echo "==> cargo test --workspace --release"
cargo test --workspace --release

echo "==> python -m pytest -q"
"$PYTHON" -m pytest -q
