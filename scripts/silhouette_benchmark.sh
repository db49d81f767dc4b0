#!/usr/bin/env bash
# Silhouette accuracy and speed, the figures of issue 5:
#  - IoU of `mocap silhouettes` (ours, and OpenCV's MOG2 as the baseline) against the exact masks
#    of rendered sequences: the CMU walk through a 4-camera ring at 540x960, MJPG video with
#    contact shadows, sensor noise 2 (clean) and 6 (noisy);
#  - time per 4-camera frame from build/bench/silhouette_bench (medians of 10 repetitions).
#   Usage: scripts/silhouette_benchmark.sh [work folder, default out/silhouette_benchmark]
set -euo pipefail
cd "$(dirname "$0")/.."
work=${1:-out/silhouette_benchmark}
mocap=build/app/mocap
mkdir -p "$work"
printf '%-8s %-7s %s\n' sequence method "mean IoU"
for noise in 2 6; do
  name=ring4_noise$noise
  $mocap render --out "$work/$name" --force --ring 4 --frames 30 --first 10 --sensor-noise $noise --seed $noise > /dev/null 2>&1
  for method in colour mog2; do
    iou=$($mocap silhouettes "$work/$name" --out "$work/${name}_$method" --force --method $method 2>/dev/null |
          awk '/mean IoU/ {print $NF}')
    printf '%-8s %-7s %s\n' "noise $noise" $method "$iou"
  done
done
build/bench/silhouette_bench --benchmark_repetitions=10 --benchmark_report_aggregates_only=true 2>/dev/null |
  awk '/_median/ {printf "%-45s %s %s\n", $1, $2, $3}'
