#!/usr/bin/env bash
# USD conformance harness: installs its Python deps (Pixar's usd-core and
# pytest, from PyPI), builds the fragtex binary, runs pytest.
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
# the test profile (optimised, see Cargo.toml): shares the build `cargo test` made
(cd "$root" && cargo build --profile test --bin fragtex)
export FRAGTEX_BIN="${CARGO_TARGET_DIR:-$root/target}/debug/fragtex"
exec "$venv/bin/python" -m pytest -q "$here" "$@"
