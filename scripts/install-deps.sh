#!/usr/bin/env bash
# Installs what the test suite needs beyond Rust: a C compiler with
# sanitizers (gcc, already on the machine), pkg-config, OpenImageIO 2.4
# (Debian) for the side-by-side host, cbindgen 0.29.4 for the header check,
# Pixar's usd-core for the USD harness, and the fragtex-farm package
# (python/, editable, with Dask, OpenImageIO, numpy, tqdm) for its tests.
# Idempotent: skips what is there.
set -euo pipefail

need_apt=()
command -v pkg-config >/dev/null || need_apt+=(pkg-config)
pkg-config --exists OpenImageIO 2>/dev/null || need_apt+=(libopenimageio-dev)
command -v maketx >/dev/null || need_apt+=(openimageio-tools)
if [ ${#need_apt[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ]; then
    echo "apt-get install ${need_apt[*]}"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need_apt[@]}" >/dev/null
  else
    echo "warning: not root, cannot install ${need_apt[*]}; tests that need them will fail" >&2
  fi
fi

if ! command -v cbindgen >/dev/null || ! cbindgen --version | grep -q '0.29.4'; then
  echo "cargo install cbindgen 0.29.4"
  cargo install cbindgen --version 0.29.4 --locked --quiet
fi

# for the fuzzing campaign of scripts/test.sh (skipped with FRAGTEX_FUZZ_SECONDS=0)
if [ "${FRAGTEX_FUZZ_SECONDS:-20}" != 0 ] && ! command -v cargo-fuzz >/dev/null; then
  echo "cargo install cargo-fuzz 0.13.2"
  cargo install cargo-fuzz --version 0.13.2 --locked --quiet
fi

if ! python3 -c 'import pxr, pytest' 2>/dev/null; then
  echo "pip install usd-core pytest"
  python3 -m pip install --quiet usd-core pytest
fi

# fragtex-farm (python/): editable, so its tests run this checkout's code;
# reinstalled when another checkout's copy (or none) is the one importable
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
farm_at=$(python3 -c 'import fragtex_farm, distributed, OpenImageIO, numpy, tqdm, pxr, pytest; print(fragtex_farm.__file__)' 2>/dev/null || true)
if [ "$farm_at" != "$root/python/fragtex_farm/__init__.py" ]; then
  echo "pip install -e python[test] (fragtex-farm, dask[distributed], openimageio, numpy, tqdm)"
  python3 -m pip install --quiet --disable-pip-version-check -e "$root/python[test]"
fi
