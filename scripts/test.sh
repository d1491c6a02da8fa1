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
# The instrumented build costs ~10 min cold on 2 cores.
fuzz_secs=${FRAGTEX_FUZZ_SECONDS:-20}
if [ "$fuzz_secs" != 0 ]; then
  step "fuzzing campaign (${fuzz_secs} s per target)"
  # shellcheck disable=SC2086
  scripts/fuzz.sh "$fuzz_secs" ${FRAGTEX_FUZZ_TARGETS:-packed filter filter_extreme svg image usd}
fi

step "all tests passed"
