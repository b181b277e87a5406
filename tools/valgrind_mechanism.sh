#!/usr/bin/env bash
# Runs the FMI 2 / FMI 3 driver fmus/tests/fmi_run.c over the Mechanism FMU under valgrind, for
# both FMI versions: the default experiment (1000 steps), a refused parameter, Reset, the
# experiment again, FreeInstance. Fails on any memory error or leak (definite, indirect,
# possible) or if a run does not end with OK.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for v in 2 3; do
  fmu=$root/build/fmus/fmi$v/Mechanism.fmu
  (mkdir -p "$work/fmi$v" && cd "$work/fmi$v" && "$root/.venv/bin/python" -m zipfile -e "$fmu" .)
  valgrind --quiet --error-exitcode=3 --leak-check=full --show-leak-kinds=definite,indirect,possible \
    --errors-for-leak-kinds=definite,indirect,possible \
    "$root/build/fmus/bin/fmi_run" "$work/fmi$v" k_b=-0.1 > "$work/run$v.json"
  grep -q '"rerun_identical": true' "$work/run$v.json"
  echo "fmi$v: $(grep -c '^  \[' "$work/run$v.json") rows"
done
echo "valgrind: no errors, no leaks"
