#!/usr/bin/env bash
# The whole test suite, from a fresh clone: installs what the tests need
# (Debian packages as root, Python packages, cbindgen), then runs format and
# lint checks, every Rust test (which drive the C tests), the header-sync
# check, the Python USD harness and the fragtex-farm tests. Exits non-zero if
# anything fails.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n==> %s\n' "$*"; }

step "installing test dependencies"
scripts/install-deps.sh

step "cargo fmt --check"
cargo fmt --all --check

step "cargo clippy --all-targets -- -D warnings"
cargo clippy --workspace --all-targets -- -D warnings

step "cargo test (Rust; C, C++ and the OpenImageIO host via the ffi drivers)"
# the OpenImageIO side-by-side test must run here, not skip
FRAGTEX_REQUIRE_OIIO=1 cargo test --workspace
# the harnesses below render with the binary that build made (building it
# alone resolves other features and recompiles)
export FRAGTEX_BIN="${CARGO_TARGET_DIR:-$PWD/target}/debug/fragtex"

if [ -x ffi/check-header.sh ]; then
  step "include/fragtex.h matches cbindgen"
  ffi/check-header.sh
fi

if [ -x tests/usd/run.sh ]; then
  step "USD conformance harness (pxr)"
  tests/usd/run.sh
fi

step "fragtex-farm: tiles and frames on Dask LocalClusters (pytest)"
python/tests/run.sh

# A short fuzzing campaign (scripts/fuzz.sh): FRAGTEX_FUZZ_SECONDS per target
# (default 20; 0 skips it), on FRAGTEX_FUZZ_TARGETS (default all of them,
# `usd` on .usda, .usdc and .usdz inputs). The corpora and regressions are
# also replayed by tests/fuzz_corpus.rs and render/tests/fuzz_corpus_usd.rs.
# The instrumented build costs ~4.5 min cold on 2 cores. It is one build:
# `filter` keeps compare tracing here (FRAGTEX_FUZZ_NO_TRACE empty), since
# its untraced build for the longer campaigns' rate (docs/fuzzing.md) would
# cost a second 4.5 min for a 20 s run.
fuzz_secs=${FRAGTEX_FUZZ_SECONDS:-20}
if [ "$fuzz_secs" != 0 ]; then
  step "fuzzing campaign (${fuzz_secs} s per target)"
  # shellcheck disable=SC2086
  FRAGTEX_FUZZ_NO_TRACE=${FRAGTEX_FUZZ_NO_TRACE-} \
    scripts/fuzz.sh "$fuzz_secs" ${FRAGTEX_FUZZ_TARGETS:-packed filter filter_extreme svg image usd}
fi

step "all tests passed"
