#!/usr/bin/env bash
# The whole test suite, from a fresh clone: installs what the tests need
# (Debian packages as root, Python packages, cbindgen), then runs format and
# lint checks, every Rust test (which drive the C tests), the header-sync
# check, and the Python USD harness. Exits non-zero if anything fails.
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

if [ -n "${FRAGTEX_FUZZ_SECONDS:-}" ]; then
  # Opt-in: the instrumented build of every dependency takes ~10 min cold
  # on 2 cores; the corpora are replayed by tests/fuzz_corpus.rs anyway.
  step "fuzzing campaign (${FRAGTEX_FUZZ_SECONDS} s per target)"
  scripts/fuzz.sh "$FRAGTEX_FUZZ_SECONDS"
fi

step "all tests passed"
