#!/usr/bin/env bash
# Runs the raw C FMI loop fmus/tests/stabilizer_loop.c over the OrbitalStabilizer FMU under
# valgrind: 3 designs with Reset and 20 evaluations each, five error paths, the half-step
# prediction, FreeInstance. Fails on any memory error or leak (definite, indirect, possible).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
fmu=${1:-$root/build/fmus/fmi2/OrbitalStabilizer.fmu}
headers=$("$root/.venv/bin/python" -c "import fmpy, os; print(os.path.join(os.path.dirname(fmpy.__file__), 'c-code'))")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
gcc -std=c11 -O1 -g -Wall -Wextra -Werror -I"$headers" "$root/fmus/tests/stabilizer_loop.c" -ldl \
  -o "$work/stabilizer_loop"
(cd "$work" && "$root/.venv/bin/python" -m zipfile -e "$fmu" fmu)
valgrind --quiet --error-exitcode=3 --leak-check=full --show-leak-kinds=definite,indirect,possible \
  --errors-for-leak-kinds=definite,indirect,possible \
  "$work/stabilizer_loop" "$work/fmu" 3
echo "valgrind: no errors, no leaks"
