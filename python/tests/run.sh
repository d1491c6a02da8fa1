#!/usr/bin/env bash
# fragtex-farm tests: Dask LocalClusters render with the fragtex binary
# (FRAGTEX_BIN, or built here in the test profile) and compare with
# single renders. The package and its deps come from scripts/install-deps.sh.
#   bash python/tests/run.sh [pytest args]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
py="${PYTHON:-python3}"
# FRAGTEX_BIN set: that binary (scripts/test.sh passes the one `cargo test
# --workspace` built); unset: build it, test profile (optimised, see
# Cargo.toml). Built alone, `--bin fragtex` resolves the renderer's features
# apart from the workspace test build, so it recompiles a few crates (~40 s).
if [ -z "${FRAGTEX_BIN:-}" ]; then
  (cd "$root" && cargo build --profile test --bin fragtex)
  export FRAGTEX_BIN="${CARGO_TARGET_DIR:-$root/target}/debug/fragtex"
fi
[ -x "$FRAGTEX_BIN" ] || { echo "FRAGTEX_BIN=$FRAGTEX_BIN is not an executable" >&2; exit 1; }
cd "$root/python"
exec "$py" -m pytest -q -p no:cacheprovider tests "$@"
