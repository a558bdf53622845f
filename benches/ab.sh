#!/bin/bash
# Compare two dem builds on a shared, noisy machine: both run `dem bench` at the same time, one
# per core (taskset), then swap cores, for ROUNDS rounds. Both see the same moment of the
# machine, so the pairs of lines compare where consecutive runs (±50 % here) cannot.
#
# usage: benches/ab.sh OLD_DEM NEW_DEM ["bench args"] [ROUNDS]
#   e.g. benches/ab.sh /tmp/dem-old target/release/dem "--n 1950,1000000 --threads 1" 2
set -euo pipefail
if [ $# -lt 2 ]; then
  echo "usage: $0 OLD_DEM NEW_DEM [\"bench args\"] [ROUNDS]" >&2
  exit 2
fi
a=$1; b=$2; args=${3:-"--n 1950 --threads 1 --repeat 3"}; rounds=${4:-2}
command -v taskset >/dev/null || { echo "taskset not found (Debian: util-linux)" >&2; exit 2; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
# The columns by the header's names (builds from before `dem bench` printed the integrator have
# one column less).
row() {
  awk 'NR == 1 { for (i = 1; i <= NF; i++) { if ($i == "N") n = i; if ($i == "ns/(p·step)") s = i; if ($i == "median") m = i } }
       NR > 1 { printf "N=%s %s (%s) | ", $n, $s, $m }' "$1"
}
echo "ns per particle-step, fastest (median); old and new at the same time on cores 0 and 1"
for k in $(seq "$rounds"); do
  for c in 0 1; do
    # shellcheck disable=SC2086
    taskset -c $c "$a" bench $args > "$tmp/a" 2> "$tmp/a.err" &
    # shellcheck disable=SC2086
    taskset -c $((1 - c)) "$b" bench $args > "$tmp/b" 2> "$tmp/b.err" &
    wait
    for x in a b; do [ -s "$tmp/$x" ] || { cat "$tmp/$x.err" >&2; exit 1; }; done
    echo "old (core $c):       $(row "$tmp/a")"
    echo "new (core $((1 - c))):       $(row "$tmp/b")"
  done
done
