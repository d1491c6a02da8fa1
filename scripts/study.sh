#!/usr/bin/env bash
# The accuracy/time study in one command: installs POV-Ray and OpenImageIO
# (Debian, as root), builds the C ABI and the OpenImageIO host, builds
# `fragtex` and runs `fragtex study` with the arguments given (e.g. --quick).
# Writes docs/study/ (CSV, tables, plots, crops) and the generated section of
# docs/study.md.
set -euo pipefail
cd "$(dirname "$0")/.."
need_apt=()
command -v povray >/dev/null || need_apt+=(povray)
command -v pkg-config >/dev/null || need_apt+=(pkg-config)
pkg-config --exists OpenImageIO 2>/dev/null || need_apt+=(libopenimageio-dev)
if [ ${#need_apt[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ]; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need_apt[@]}" >/dev/null
  else
    echo "warning: not root, cannot install ${need_apt[*]}; the study skips what is missing" >&2
  fi
fi
target="${CARGO_TARGET_DIR:-target}"
cargo build --release --bin fragtex
args=()
if pkg-config --exists OpenImageIO 2>/dev/null; then
  cargo build --release -p fragtex-ffi
  host="$target/release/oiio_host"
  # the host and the OpenImageIO adapter it swaps in (ffi/oiio), as
  # ffi/install.sh would build them, linked statically to libfragtex
  g++ -std=c++17 -O2 examples/oiio_host/oiio_host.cpp ffi/oiio/fragtex_oiio.cpp -Iinclude \
    $(pkg-config --cflags --libs OpenImageIO) \
    "$target/release/libfragtex.a" -lgcc_s -lutil -lrt -lpthread -lm -ldl -lc -pthread \
    -o "$host"
  args+=(--oiio-host "$host")
fi
exec "$target/release/fragtex" study "${args[@]}" "$@"
