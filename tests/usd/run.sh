#!/usr/bin/env bash
# USD conformance harness: installs its Python deps (Pixar's usd-core and
# pytest, from PyPI), builds the fragtex binary (unless FRAGTEX_BIN names
# one), runs pytest.
#   bash tests/usd/run.sh [pytest args]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
py="${PYTHON:-python3}"
venv="${FRAGTEX_USD_VENV:-$root/target/usd-venv}"
if [ ! -x "$venv/bin/python" ]; then
  "$py" -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check "usd-core>=24" "pytest>=7"
# FRAGTEX_BIN set: that binary (scripts/test.sh passes the one `cargo test
# --workspace` built); unset: build it, test profile (optimised, see
# Cargo.toml). Built alone, `--bin fragtex` resolves the renderer's features
# apart from the workspace test build, so it recompiles a few crates (~40 s).
if [ -z "${FRAGTEX_BIN:-}" ]; then
  (cd "$root" && cargo build --profile test --bin fragtex)
  export FRAGTEX_BIN="${CARGO_TARGET_DIR:-$root/target}/debug/fragtex"
fi
[ -x "$FRAGTEX_BIN" ] || { echo "FRAGTEX_BIN=$FRAGTEX_BIN is not an executable" >&2; exit 1; }
exec "$venv/bin/python" -m pytest -q "$here" "$@"
