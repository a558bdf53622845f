#!/bin/bash
# What this machine gives two independent runs: one single-threaded `dem bench` alone, then two
# of them at once (one per core, sharing nothing but the machine's caches and memory), then one
# run on two threads, for ROUNDS rounds. "aggregate" is 2 × alone / (mean of the two at once):
# the two-thread speed-up that no sharing between threads could cost — the ceiling a
# two-thread run can reach on this machine at that moment.
#
# usage: benches/two-runs.sh DEM N [ROUNDS]
#   e.g. benches/two-runs.sh target/release/dem 100000 3
set -euo pipefail
if [ $# -lt 2 ]; then
  echo "usage: $0 DEM N [ROUNDS]" >&2
  exit 2
fi
dem=$1; n=$2; rounds=${3:-3}
command -v taskset >/dev/null || { echo "taskset not found (Debian: util-linux)" >&2; exit 2; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
ns() { tail -n 1 "$1" | awk '{print $5}'; }
echo "N = $n, ns per particle-step (fastest of 3): alone | two at once | two threads → aggregate, speed-up"
for k in $(seq "$rounds"); do
  taskset -c 0 "$dem" bench --n "$n" --threads 1 > "$tmp/alone" 2> /dev/null
  taskset -c 0 "$dem" bench --n "$n" --threads 1 > "$tmp/a" 2> /dev/null &
  taskset -c 1 "$dem" bench --n "$n" --threads 1 > "$tmp/b" 2> /dev/null &
  wait
  "$dem" bench --n "$n" --threads 2 > "$tmp/two" 2> /dev/null
  alone=$(ns "$tmp/alone"); a=$(ns "$tmp/a"); b=$(ns "$tmp/b"); two=$(ns "$tmp/two")
  awk -v s="$alone" -v a="$a" -v b="$b" -v t="$two" 'BEGIN {
    printf "  %.1f | %.1f %.1f | %.1f → aggregate %.2f×, two threads %.2f×\n", s, a, b, t, 2 * s / ((a + b) / 2), s / t }'
done
