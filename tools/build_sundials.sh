#!/usr/bin/env bash
# Build an optimised, static, position-independent CVODE (SUNDIALS) into build/sundials.
# Debian's libsundials-dev is compiled at -O0 (about 2.8x slower) and pulls ~700 MB of
# dependencies, so we build CVODE alone from Debian's own source package instead.
# A user with their own SUNDIALS (>= 6) skips this by setting SUNDIALS_DIR.
set -euo pipefail
prefix=${1:?usage: build_sundials.sh PREFIX}
[ -f "$prefix/lib/libsundials_cvode.a" ] && [ -f "$prefix/lib/libsundials_arkode.a" ] && exit 0
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
suite=$(. /etc/os-release && echo "$VERSION_CODENAME")
if ! grep -rqs '^Types: deb-src' /etc/apt/sources.list.d/ && ! grep -qs '^deb-src' /etc/apt/sources.list; then
  printf 'Types: deb-src\nURIs: http://deb.debian.org/debian\nSuites: %s\nComponents: main\nSigned-By: /usr/share/keyrings/debian-archive-keyring.gpg\n' \
    "$suite" > /etc/apt/sources.list.d/sundials-src.sources
  apt-get update -qq
fi
(cd "$work" && apt-get source --download-only -qq sundials)
tar -xf "$work"/sundials_*.orig.tar.* -C "$work"
src=$(find "$work" -maxdepth 1 -type d -name 'sundials-*' | head -n 1)
cmake -S "$src" -B "$work/build" -G Ninja \
  -DCMAKE_BUILD_TYPE=Release -DCMAKE_INSTALL_PREFIX="$prefix" \
  -DBUILD_SHARED_LIBS=OFF -DBUILD_STATIC_LIBS=ON -DCMAKE_POSITION_INDEPENDENT_CODE=ON \
  -DBUILD_ARKODE=ON -DBUILD_CVODES=OFF -DBUILD_IDA=OFF -DBUILD_IDAS=OFF -DBUILD_KINSOL=OFF \
  -DBUILD_CVODE=ON -DEXAMPLES_ENABLE_C=OFF -DEXAMPLES_ENABLE_CXX=OFF -DEXAMPLES_INSTALL=OFF \
  -DENABLE_MPI=OFF -DENABLE_OPENMP=OFF -DENABLE_PTHREAD=OFF -DBUILD_FORTRAN_MODULE_INTERFACE=OFF \
  -DSUNDIALS_INDEX_SIZE=64 > "$work/cmake.log"
cmake --build "$work/build" -j "$(nproc)" > "$work/build.log"
cmake --install "$work/build" > /dev/null
echo "CVODE installed in $prefix"
