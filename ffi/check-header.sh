#!/bin/sh
# Regenerate include/fragtex.h into a temporary file with the pinned cbindgen
# and fail (exit 1) if it differs from the checked-in header.
# Usage: ffi/check-header.sh            (check)
#        ffi/check-header.sh --update   (rewrite include/fragtex.h)
# Needs: cargo install cbindgen --version 0.29.4 --locked
set -eu
here=$(cd "$(dirname "$0")" && pwd)
root=$(dirname "$here")
want="0.29.4"
have=$(cbindgen --version 2>/dev/null | awk '{print $2}') || have=""
if [ "$have" != "$want" ]; then
    echo "check-header: cbindgen $want required, found '${have:-none}'" >&2
    echo "  cargo install cbindgen --version $want --locked" >&2
    exit 2
fi
tmp=$(mktemp "${TMPDIR:-/tmp}/fragtex-h.XXXXXX")
trap 'rm -f "$tmp"' EXIT
cd "$root"
cbindgen --quiet --config ffi/cbindgen.toml --crate fragtex-ffi --output "$tmp" ffi
if [ "${1:-}" = "--update" ]; then
    cp "$tmp" include/fragtex.h
    echo "check-header: include/fragtex.h updated"
    exit 0
fi
if ! diff -u include/fragtex.h "$tmp"; then
    echo "check-header: include/fragtex.h is out of date; run ffi/check-header.sh --update" >&2
    exit 1
fi
echo "check-header: include/fragtex.h is up to date"
