#!/usr/bin/env bash
# fragtex-farm tests: Dask LocalClusters render with the fragtex binary
# (built here, test profile: the build `cargo test` made) and compare with
# single renders. The package and its deps come from scripts/install-deps.sh.
#   bash python/tests/run.sh [pytest args]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
py="${PYTHON:-python3}"
(cd "$root" && cargo build --profile test --bin fragtex)
export FRAGTEX_BIN="${CARGO_TARGET_DIR:-$root/target}/debug/fragtex"
cd "$root/python"
exec "$py" -m pytest -q -p no:cacheprovider tests "$@"
