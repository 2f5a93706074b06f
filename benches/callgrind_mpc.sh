#!/usr/bin/env bash
# Instructions of one MPC update + solve per formulation, counted by callgrind on the same seeded
# instances (benches/mpc_solve.rs --callgrind: the patterns are built first, then only
# `measured_solve` is counted), for the instances with hazard and slope rows and with slope rows
# only. Prints instructions per solve and per interior-point iteration and the ratio to the full
# formulation (the d103821 one).
# Usage: benches/callgrind_mpc.sh [instances]   (default 20; needs valgrind)
set -euo pipefail
cd "$(dirname "$0")/.."
instances="${1:-20}"
command -v valgrind >/dev/null || { echo "valgrind not found (apt-get install valgrind)" >&2; exit 1; }
bin=$(cargo bench --bench mpc_solve --no-run --message-format=json 2>/dev/null \
  | sed -n 's/.*"executable":"\([^"]*mpc_solve[^"]*\)".*/\1/p' | tail -1)
[ -x "$bin" ] || { echo "could not build the mpc_solve bench" >&2; exit 1; }
out=$(mktemp -d)
for rows in both slope; do
  declare -A per_solve=()
  for f in full sparse condensed; do
    valgrind --tool=callgrind --callgrind-out-file="$out/$f.out" \
      --toggle-collect='*measured_solve*' "$bin" --callgrind "$f" --cbf "$rows" \
      --instances "$instances" >"$out/$f.log" 2>&1
    total=$(sed -n 's/^summary: //p; s/^totals: //p' "$out/$f.out" | head -1)
    iterations=$(sed -n 's/.* \([0-9]*\) iterations$/\1/p' "$out/$f.log")
    per_solve[$f]=$((total / instances))
    echo "cbf=$rows $f: $instances solves, $iterations iterations;" \
      "$((total / instances)) instructions per solve, $((total / iterations)) per iteration"
  done
  for f in sparse condensed; do
    awk -v a="${per_solve[full]}" -v b="${per_solve[$f]}" -v f="$f" -v r="$rows" \
      'BEGIN { printf "cbf=%s full / %s instruction ratio: %.2f\n", r, f, a / b }'
  done
done
rm -rf "$out"
