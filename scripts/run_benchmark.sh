#!/usr/bin/env bash
# Tracks and scores every sequence of the standard benchmark (scripts/make_benchmark.sh) and
# prints one table. Tracker output and eval.json / eval.png go to <sequence>_track/.
#
# Usage: scripts/run_benchmark.sh [BENCHMARK_DIR] [extra `mocap track` options...]
set -euo pipefail
cd "$(dirname "$0")/.."
dir=${1:-out/benchmark}
shift || true
mocap=${MOCAP:-build/app/mocap}  # another build: MOCAP=path/to/mocap
[ -d "$dir" ] || scripts/make_benchmark.sh "$dir"
printf "%-26s %7s %9s %9s %10s %8s %9s %7s %9s %9s\n" sequence frames MPJPE PA-MPJPE bone_len flex_deg skate ok solve_ms single_ms
for sequence in "$dir"/*/; do
  sequence=${sequence%/}
  # Only sequences (scripts/physics_benchmark.sh leaves its tracks beside them).
  [ -f "$sequence/sequence.json" ] || continue
  name=$(basename "$sequence")
  track="${sequence}_track"
  rm -rf "$track"
  $mocap track "$sequence" --out "$track" "$@" > "$track.log" 2>&1 || { echo "$name: track failed (see $track.log)"; continue; }
  $mocap eval "$track" --groundtruth "$sequence" > "$track.eval.txt" 2>&1 || { echo "$name: eval failed"; continue; }
  solve=$(grep -o 'solve [0-9.]* ms, IoU' "$track.log" | awk '{print $2}')
  single=$(grep -o 'median solve [0-9.]*' "$track.log" | awk '{print $3}')
  awk -v name="$name" -v solve="$solve" -v single="${single:--}" '
    /frames scored/ { for (i = 2; i < NF; ++i) if ($i == "of") { scored = $(i - 1); total = $(i + 1) } }
    /^  MPJPE/ { mpjpe = $3 }
    /^  PA-MPJPE/ { pa = $3 }
    /bone length error/ { bone = $5 }
    /flexion error/ { flex = $4 }
    /foot skate/ { skate = $4 }
    END { printf "%-26s %7s %9s %9s %10s %8s %9s %7s %9s %9s\n", name, total, mpjpe, pa, bone, flex, skate, scored, solve, single }
  ' "$track.eval.txt"
done
echo "(mm; flex_deg = knee, hip and elbow flexion angle error in degrees; skate in mm per contact frame; ok = frames tracked with status ok; solve = ms per frame, the first"
echo " frame's search and the window included; single = median ms of the frames tracked one by one after the window)"
