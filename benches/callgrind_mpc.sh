#!/usr/bin/env bash
# Instructions of one MPC update + solve per formulation, counted by callgrind on the same seeded
# instances (benches/mpc_solve.rs --callgrind: the patterns are built first, then only
# `measured_solve` is counted), for the instances with hazard and slope rows and with slope rows
# only, and on a receding-horizon sequence with and without the predicted active set. Prints
# instructions per solve and per interior-point iteration and the ratio to the full formulation
# (the d103821 one).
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
# The receding-horizon sequence (slope rows), solved in order: d103821's formulation (full, no
# active set) against the default (sparse with the predicted active set) and full with it.
declare -A rec=()
for c in "full off" "sparse off" "sparse on" "full on"; do
  set -- $c
  valgrind --tool=callgrind --callgrind-out-file="$out/rec_$1_$2.out" \
    --toggle-collect='*measured_solve*' "$bin" --callgrind "$1" --cbf receding --active-set "$2" \
    --instances "$instances" >"$out/rec_$1_$2.log" 2>&1
  total=$(sed -n 's/^summary: //p; s/^totals: //p' "$out/rec_$1_$2.out" | head -1)
  rec["$1 $2"]=$((total / instances))
  echo "cbf=receding $1 active_set=$2: $(sed -n 's/^[a-z]*: //p' "$out/rec_$1_$2.log");" \
    "$((total / instances)) instructions per solve"
done
for c in "sparse off" "sparse on" "full on"; do
  awk -v a="${rec[full off]}" -v b="${rec[$c]}" -v c="$c" \
    'BEGIN { printf "cbf=receding %s / full (d103821) instruction ratio: %.3f\n", c, b / a }'
done
rm -rf "$out"
