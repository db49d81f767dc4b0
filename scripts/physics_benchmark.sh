#!/usr/bin/env bash
# Tracks benchmark sequences (scripts/make_benchmark.sh) with the physics prior off and on, one
# after the other in one run, scores both against the ground truth and prints one table
# (scripts/physics_table.py). Tracks go to <sequence>_physics_off/ and <sequence>_physics_on/.
#
# Usage: scripts/physics_benchmark.sh [BENCHMARK_DIR] [SEQUENCE...]
#   default: the noisy sequences and the hop clips of out/benchmark (hop_flight_*: the window with the flight)
set -euo pipefail
cd "$(dirname "$0")/.."
dir=${1:-out/benchmark}
shift || true
sequences=("$@")
if [ ${#sequences[@]} -eq 0 ]; then
  sequences=(walk_ring6_mean_noisy stop_ring6_female_noisy walk_p2s_male_noisy hop_flight_ring6_female_noisy hop_ring6_female_clean hop_p2s_mean_clean)
fi
mocap=build/app/mocap
[ -d "$dir" ] || scripts/make_benchmark.sh "$dir"
for name in "${sequences[@]}"; do
  sequence="$dir/$name"
  for mode in off on; do
    track="${sequence}_physics_$mode"
    rm -rf "$track"
    extra=()
    [ "$mode" = on ] && extra=(--physics)
    $mocap track "$sequence" --out "$track" "${extra[@]}" > "$track.log" 2>&1 || { echo "$name $mode: track failed (see $track.log)"; continue; }
    $mocap eval "$track" --groundtruth "$sequence" > "$track.eval.txt" 2>&1 || echo "$name $mode: eval failed"
  done
done
python3 scripts/physics_table.py "$dir" "${sequences[@]}"
