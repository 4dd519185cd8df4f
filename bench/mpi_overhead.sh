#!/usr/bin/env bash
# The MPI overhead on one machine (docs/distributed.md, issue 16): the same bake as one process
# at 1 and 2 threads and on 1 and 2 MPI ranks of 1 thread each, alternated in the same run,
# REPS times each; prints each configuration's median wall time and the ratios
#   ranks 2 × 1 thread / 1 process × 2 threads   (what MPI costs against threads)
#   rank 1 / 1 process × 1 thread                 (what initialising MPI and the checks cost)
# and checks that every run wrote the same bytes.
# Usage: bench/mpi_overhead.sh [SCENE] [REPS] [extra nimbus bake flags…]
set -euo pipefail
cd "$(dirname "$0")/.."
scene=${1:-scenes/two_rooms/two_rooms.json}
reps=${2:-3}
shift $(( $# > 2 ? 2 : $# )) || true
bin=build/bin/nimbus
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
mpirun=(mpirun --oversubscribe --allow-run-as-root)
declare -A times
run() { # name, command…
  local name=$1; shift
  local t0 t1
  t0=$(date +%s.%N)
  "$@" -o "$out/$name.nprobe" --error-points 8 "${extra[@]}" > "$out/$name.log" 2>&1
  t1=$(date +%s.%N)
  times[$name]+="$(awk -v a="$t0" -v b="$t1" 'BEGIN { print b - a }') "
  cmp -s "$out/$name.nprobe" "$out/plain1.nprobe" || { [ "$name" = plain1 ] || { echo "mpi_overhead: $name wrote other bytes" >&2; exit 1; }; }
}
extra=("$@")
for ((r = 0; r < reps; ++r)); do
  run plain1 "$bin" bake "$scene" --threads 1
  run plain2 "$bin" bake "$scene" --threads 2
  run np1 "${mpirun[@]}" -np 1 "$bin" bake "$scene" --threads 1
  run np2 "${mpirun[@]}" -np 2 "$bin" bake "$scene" --threads 1
done
median() { tr ' ' '\n' | grep . | sort -g | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2}'; }
declare -A med
for k in plain1 plain2 np1 np2; do med[$k]=$(echo "${times[$k]}" | median); done
echo "scene $scene, $reps runs each, medians of wall time (every run wrote the same bytes):"
printf "  1 process, 1 thread   %8.2f s\n  1 process, 2 threads  %8.2f s\n  1 rank,    1 thread   %8.2f s\n  2 ranks,   1 thread   %8.2f s\n" \
  "${med[plain1]}" "${med[plain2]}" "${med[np1]}" "${med[np2]}"
printf "  2 ranks x 1 thread / 1 process x 2 threads = %.3f\n  1 rank / 1 process (1 thread)               = %.3f\n" \
  "$(awk -v a="${med[np2]}" -v b="${med[plain2]}" 'BEGIN { print a / b }')" "$(awk -v a="${med[np1]}" -v b="${med[plain1]}" 'BEGIN { print a / b }')"
