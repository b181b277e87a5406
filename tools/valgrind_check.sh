#!/usr/bin/env bash
# Runs the raw C FMI loop (fmus/tests/fmu_loop.c) over the ZeroDynamics FMU under valgrind:
# 20 evaluations with Reset, a rejected value, an infeasible design, a recovery, FreeInstance.
# Fails on any memory error or leak (definite, indirect or possible).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
fmu=${1:-$root/build/fmus/fmi2/ZeroDynamics.fmu}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
(cd "$work" && "$root/.venv/bin/python" -m zipfile -e "$fmu" fmu)
valgrind --quiet --error-exitcode=3 --leak-check=full --show-leak-kinds=definite,indirect,possible \
  --errors-for-leak-kinds=definite,indirect,possible \
  "$root/build/fmus/bin/fmu_loop" "$work/fmu" 20
echo "valgrind: no errors, no leaks"
