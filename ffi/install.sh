#!/bin/sh
# Install the fragtex C library, header and pkg-config file, and the
# OpenImageIO adapter (a C++ library) when OpenImageIO is found.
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
# and, if `pkg-config OpenImageIO` succeeds (Debian: libopenimageio-dev),
# the OIIO::TextureSystem adapter (ffi/oiio/fragtex_oiio.cpp):
#   PREFIX/lib/libfragtex_oiio.so.X.Y.Z (+ .so.X, .so links), libfragtex_oiio.a
#   PREFIX/include/fragtex_oiio.hpp
#   PREFIX/lib/pkgconfig/fragtex-oiio.pc
# Then: cc host.c $(PKG_CONFIG_PATH=PREFIX/lib/pkgconfig pkg-config --cflags --libs fragtex)
#       c++ -std=c++17 host.cpp $(PKG_CONFIG_PATH=... pkg-config --cflags --libs fragtex-oiio)
#
# Environment:
#   DESTDIR         staged install root (files go to $DESTDIR$PREFIX/...,
#                   the .pc still says PREFIX)
#   FRAGTEX_LIB_DIR use the libfragtex.{so,a} and fragtex-scene-loader
#                   already built there instead of running
#                   `cargo build -p fragtex-ffi --release` (a static library
#                   built without FRAGTEX_LIBEXECDIR=PREFIX/libexec/fragtex
#                   then needs FRAGTEX_SCENE_LOADER or a loader_path)
#   CXX             C++ compiler for the adapter (default c++)
#   FRAGTEX_REQUIRE_OIIO=1  fail instead of skipping the adapter when
#                   OpenImageIO is not found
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

# The OpenImageIO adapter: a C++17 library against the system's
# OpenImageIO 2.4 and the libfragtex just installed.
if ! pkg-config --exists OpenImageIO 2>/dev/null; then
    if [ -n "${FRAGTEX_REQUIRE_OIIO:-}" ]; then
        echo "install.sh: OpenImageIO not found by pkg-config (apt-get install libopenimageio-dev)" >&2
        exit 1
    fi
    echo "install.sh: OpenImageIO not found by pkg-config: fragtex-oiio not built"
    exit 0
fi
cxx=${CXX:-c++}
build=$(mktemp -d "${TMPDIR:-/tmp}/fragtex-oiio.XXXXXX")
trap 'rm -rf "$build"' EXIT
oiio_cflags=$(pkg-config --cflags OpenImageIO)
oiio_libs=$(pkg-config --libs OpenImageIO)
# shellcheck disable=SC2086
"$cxx" -std=c++17 -O2 -fPIC -Wall -Wextra -I"$root/include" $oiio_cflags \
    -c "$here/oiio/fragtex_oiio.cpp" -o "$build/fragtex_oiio.o"
# shellcheck disable=SC2086
"$cxx" -shared -Wl,-soname,libfragtex_oiio.so.$major "$build/fragtex_oiio.o" \
    -L"$dest/lib" -lfragtex $oiio_libs -o "$build/libfragtex_oiio.so"
ar rcs "$build/libfragtex_oiio.a" "$build/fragtex_oiio.o"
install -m 0755 "$build/libfragtex_oiio.so" "$dest/lib/libfragtex_oiio.so.$version"
ln -sf "libfragtex_oiio.so.$version" "$dest/lib/libfragtex_oiio.so.$major"
ln -sf "libfragtex_oiio.so.$major" "$dest/lib/libfragtex_oiio.so"
install -m 0644 "$build/libfragtex_oiio.a" "$dest/lib/libfragtex_oiio.a"
install -m 0644 "$root/include/fragtex_oiio.hpp" "$dest/include/fragtex_oiio.hpp"
sed -e "s|@PREFIX@|$prefix|" -e "s|@VERSION@|$version|" \
    "$here/fragtex-oiio.pc.in" > "$dest/lib/pkgconfig/fragtex-oiio.pc"
echo "installed fragtex-oiio $version (OpenImageIO $(pkg-config --modversion OpenImageIO)) into $dest"
