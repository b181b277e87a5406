#!/usr/bin/env bash
# Build an optimised, static, position-independent SUNDIALS (CVODE and ARKODE) into PREFIX,
# for Linux (the host) or, cross-compiled with Debian's mingw-w64, for 64-bit Windows.
#   build_sundials.sh PREFIX [linux|win64]
# Debian's libsundials-dev is compiled at -O0 (about 2.8x slower) and pulls ~700 MB of
# dependencies, so we build the two integrators alone from Debian's own source package
# instead (downloaded once into build/sundials-src, shared by both targets). Both targets get
# the same CMake configuration; win64 only adds the cross compiler (tools/mingw-w64.cmake).
# A user with their own SUNDIALS (>= 6) skips this by setting SUNDIALS_DIR.
set -euo pipefail
prefix=${1:?usage: build_sundials.sh PREFIX [linux|win64]}
target=${2:-linux}
root=$(cd "$(dirname "$0")/.." && pwd)
case "$target" in
  linux) toolchain=() ;;
  win64)
    command -v x86_64-w64-mingw32-gcc >/dev/null || {
      echo "build_sundials.sh: x86_64-w64-mingw32-gcc not found: install gcc-mingw-w64-x86-64" \
        "(make setup does), or build Linux only with WINDOWS=0" >&2
      exit 1
    }
    toolchain=(-DCMAKE_TOOLCHAIN_FILE="$root/tools/mingw-w64.cmake") ;;
  *) echo "build_sundials.sh: unknown target $target (linux or win64)" >&2; exit 2 ;;
esac
# an existing build counts only if it has every integrator the FMUs link
[ -f "$prefix/lib/libsundials_cvode.a" ] && [ -f "$prefix/lib/libsundials_arkode.a" ] && exit 0
src_cache=${SUNDIALS_SRC_CACHE:-$(dirname "$prefix")/sundials-src}
mkdir -p "$src_cache"
if ! compgen -G "$src_cache/sundials_*.orig.tar.*" >/dev/null; then
  suite=$(. /etc/os-release && echo "$VERSION_CODENAME")
  if ! grep -rqs '^Types: deb-src' /etc/apt/sources.list.d/ && ! grep -qs '^deb-src' /etc/apt/sources.list; then
    printf 'Types: deb-src\nURIs: http://deb.debian.org/debian\nSuites: %s\nComponents: main\nSigned-By: /usr/share/keyrings/debian-archive-keyring.gpg\n' \
      "$suite" > /etc/apt/sources.list.d/sundials-src.sources
    apt-get update -qq
  fi
  (cd "$src_cache" && apt-get source --download-only -qq sundials 2>&1 | grep -v 'unsandboxed as root' >&2 || true)
  compgen -G "$src_cache/sundials_*.orig.tar.*" >/dev/null || { echo "could not download Debian's sundials source package" >&2; exit 1; }
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
tar -xf "$src_cache"/sundials_*.orig.tar.* -C "$work"
src=$(find "$work" -maxdepth 1 -type d -name 'sundials-*' | head -n 1)
cmake -S "$src" -B "$work/build" -G Ninja "${toolchain[@]}" \
  -DCMAKE_BUILD_TYPE=Release -DCMAKE_INSTALL_PREFIX="$prefix" \
  -DBUILD_SHARED_LIBS=OFF -DBUILD_STATIC_LIBS=ON -DCMAKE_POSITION_INDEPENDENT_CODE=ON \
  -DBUILD_ARKODE=ON -DBUILD_CVODES=OFF -DBUILD_IDA=OFF -DBUILD_IDAS=OFF -DBUILD_KINSOL=OFF \
  -DBUILD_CVODE=ON -DEXAMPLES_ENABLE_C=OFF -DEXAMPLES_ENABLE_CXX=OFF -DEXAMPLES_INSTALL=OFF \
  -DENABLE_MPI=OFF -DENABLE_OPENMP=OFF -DENABLE_PTHREAD=OFF -DBUILD_FORTRAN_MODULE_INTERFACE=OFF \
  -DSUNDIALS_INDEX_SIZE=64 > "$work/cmake.log" 2>&1 || { tail -n 30 "$work/cmake.log"; exit 1; }
cmake --build "$work/build" -j "$(nproc)" > "$work/build.log" 2>&1 || { tail -n 30 "$work/build.log"; exit 1; }
cmake --install "$work/build" > /dev/null
echo "SUNDIALS (CVODE, ARKODE) for $target installed in $prefix"
