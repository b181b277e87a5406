#!/usr/bin/env bash
# Build an optimised, static, position-independent SUNDIALS (CVODE and ARKODE) into PREFIX,
# for Linux (the host) or cross-compiled: 64-bit Windows with Debian's mingw-w64, macOS
# (x86_64 or arm64, 11.0 and later) with zig's C compiler (the pinned ziglang from PyPI).
#   build_sundials.sh PREFIX [linux|win64|macos-x86_64|macos-aarch64]
# (macOS: ZIG=/path/to/zig in the environment.)
# Debian's libsundials-dev is compiled at -O0 (about 2.8x slower) and pulls ~700 MB of
# dependencies, so we build the two integrators alone from Debian's own source package
# instead (downloaded once into build/sundials-src, shared by every target). Every target gets
# the same CMake configuration; a cross target adds its compiler (win64: tools/mingw-w64.cmake)
# and, for macOS, -fvisibility=hidden: zig's Mach-O linker has no --exclude-libs, so this is
# what keeps SUNDIALS' symbols out of the FMU's exports there.
# A user with their own SUNDIALS (>= 6) skips this by setting SUNDIALS_DIR.
set -euo pipefail
prefix=${1:?usage: build_sundials.sh PREFIX [linux|win64|macos-x86_64|macos-aarch64]}
target=${2:-linux}
root=$(cd "$(dirname "$0")/.." && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
case "$target" in
  linux) toolchain=() ;;
  win64)
    command -v x86_64-w64-mingw32-gcc >/dev/null || {
      echo "build_sundials.sh: x86_64-w64-mingw32-gcc not found: install gcc-mingw-w64-x86-64" \
        "(make setup does), or build Linux only with WINDOWS=0" >&2
      exit 1
    }
    toolchain=(-DCMAKE_TOOLCHAIN_FILE="$root/tools/mingw-w64.cmake") ;;
  macos-x86_64 | macos-aarch64)
    zig=${ZIG:-}
    [ -x "$zig" ] || {
      echo "build_sundials.sh: no zig (ZIG=$zig): pip install ziglang (make setup does), or build" \
        "without macOS with MACOS=0" >&2
      exit 1
    }
    arch=${target#macos-}
    export ZIG_GLOBAL_CACHE_DIR=${ZIG_GLOBAL_CACHE_DIR:-$(dirname "$prefix")/zig-cache}
    mkdir -p "$work/bin"
    # CMake wants one program per tool: zig's, behind three two-line scripts
    printf '#!/bin/sh\nexec "%s" cc -target %s-macos.11.0 "$@"\n' "$zig" "$arch" > "$work/bin/cc"
    printf '#!/bin/sh\nexec "%s" ar "$@"\n' "$zig" > "$work/bin/ar"
    printf '#!/bin/sh\nexec "%s" ranlib "$@"\n' "$zig" > "$work/bin/ranlib"
    chmod +x "$work/bin/"*
    toolchain=(-DCMAKE_SYSTEM_NAME=Darwin -DCMAKE_SYSTEM_PROCESSOR="$arch"
      -DCMAKE_C_COMPILER="$work/bin/cc" -DCMAKE_AR="$work/bin/ar" -DCMAKE_RANLIB="$work/bin/ranlib"
      -DCMAKE_FIND_ROOT_PATH_MODE_PROGRAM=NEVER -DCMAKE_C_FLAGS=-fvisibility=hidden) ;;
  *) echo "build_sundials.sh: unknown target $target (linux, win64, macos-x86_64, macos-aarch64)" >&2; exit 2 ;;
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
cmake --install "$work/build" > /dev/null 2>&1
echo "SUNDIALS (CVODE, ARKODE) for $target installed in $prefix"
