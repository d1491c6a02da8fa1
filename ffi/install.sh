#!/bin/sh
# Install the fragtex C library, header and pkg-config file.
#
#   ffi/install.sh PREFIX          # e.g. /usr/local, $HOME/.local
#
# Puts:
#   PREFIX/lib/libfragtex.so.X.Y.Z (+ libfragtex.so.X, libfragtex.so links)
#   PREFIX/lib/libfragtex.a
#   PREFIX/include/fragtex.h
#   PREFIX/lib/pkgconfig/fragtex.pc
#   PREFIX/libexec/fragtex/fragtex-scene-loader  (the isolated scene loader
#                   fragtex_scene_from_file runs as a child process; found
#                   from libfragtex.so's own location, and compiled into the
#                   library as PREFIX/libexec/fragtex for static links)
# Then: cc host.c $(PKG_CONFIG_PATH=PREFIX/lib/pkgconfig pkg-config --cflags --libs fragtex)
#
# Environment:
#   DESTDIR         staged install root (files go to $DESTDIR$PREFIX/...,
#                   the .pc still says PREFIX)
#   FRAGTEX_LIB_DIR use the libfragtex.{so,a} and fragtex-scene-loader
#                   already built there instead of running
#                   `cargo build -p fragtex-ffi --release` (a static library
#                   built without FRAGTEX_LIBEXECDIR=PREFIX/libexec/fragtex
#                   then needs FRAGTEX_SCENE_LOADER or a loader_path)
set -eu
if [ $# -ne 1 ]; then
    echo "usage: $0 PREFIX" >&2
    exit 2
fi
prefix=$1
case "$prefix" in
    /*) ;;
    *) echo "install.sh: PREFIX must be an absolute path" >&2; exit 2 ;;
esac
here=$(cd "$(dirname "$0")" && pwd)
root=$(dirname "$here")
version=$(sed -n '/^\[workspace.package\]/,/^\[/s/^version *= *"\(.*\)"/\1/p' "$root/Cargo.toml")
major=${version%%.*}

if [ -n "${FRAGTEX_LIB_DIR:-}" ]; then
    libdir_src=$FRAGTEX_LIB_DIR
else
    # the static library cannot find the loader from its own location (it
    # is inside the host executable): compile the install directory in
    (cd "$root" && FRAGTEX_LIBEXECDIR="$prefix/libexec/fragtex" \
        cargo build -p fragtex-ffi --release)
    libdir_src=${CARGO_TARGET_DIR:-$root/target}/release
fi
for f in libfragtex.so libfragtex.a fragtex-scene-loader; do
    [ -f "$libdir_src/$f" ] || { echo "install.sh: $libdir_src/$f not found" >&2; exit 1; }
done

dest=${DESTDIR:-}$prefix
mkdir -p "$dest/lib/pkgconfig" "$dest/include" "$dest/libexec/fragtex"
install -m 0755 "$libdir_src/libfragtex.so" "$dest/lib/libfragtex.so.$version"
ln -sf "libfragtex.so.$version" "$dest/lib/libfragtex.so.$major"
ln -sf "libfragtex.so.$major" "$dest/lib/libfragtex.so"
install -m 0644 "$libdir_src/libfragtex.a" "$dest/lib/libfragtex.a"
install -m 0755 "$libdir_src/fragtex-scene-loader" "$dest/libexec/fragtex/fragtex-scene-loader"
install -m 0644 "$root/include/fragtex.h" "$dest/include/fragtex.h"
sed -e "s|@PREFIX@|$prefix|" -e "s|@VERSION@|$version|" \
    -e "s|@NATIVE_STATIC_LIBS@|-lgcc_s -lutil -lrt -lpthread -lm -ldl -lc|" \
    "$here/fragtex.pc.in" > "$dest/lib/pkgconfig/fragtex.pc"
echo "installed fragtex $version into $dest"
