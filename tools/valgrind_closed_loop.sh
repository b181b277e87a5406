#!/usr/bin/env bash
# Runs the raw C closed loop fmus/tests/closed_loop.c over the Mechanism and OrbitalStabilizer
# FMUs (FMI 2) under valgrind: 300 steps of 1 ms, twice with Reset in between, without and
# with the delay compensation, the outputs computed only when read, FreeInstance. Fails on any
# memory error or leak (definite, indirect, possible). Prints the driver's line per run.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for m in Mechanism OrbitalStabilizer; do
  (mkdir -p "$work/$m" && cd "$work/$m" && "$root/.venv/bin/python" -m zipfile -e "$root/build/fmus/fmi2/$m.fmu" .)
done
for delay in 0 1; do
  valgrind --quiet --error-exitcode=3 --leak-check=full --show-leak-kinds=definite,indirect,possible \
    --errors-for-leak-kinds=definite,indirect,possible \
    "$root/build/fmus/bin/closed_loop" "$work/Mechanism" "$work/OrbitalStabilizer" 300 1e-3 $delay 2
done
echo "valgrind: no errors, no leaks"
