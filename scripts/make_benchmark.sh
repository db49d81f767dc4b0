#!/usr/bin/env bash
# Builds the project's standard tracking benchmark from the shipped assets: the walk, hop and
# start-walk-stop clips on three bodies (the default model's mean body and two MakeHuman subjects
# outside it), seen by a six-camera ring and by the Pose2Sim rig (4 cameras, images halved to
# 544x960), with exact and with noisy silhouettes. Deterministic (fixed seeds).
#
# Usage: scripts/make_benchmark.sh [OUT_DIR]      (default out/benchmark)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/benchmark}
mocap=build/app/mocap
[ -x "$mocap" ] || scripts/setup.sh
mkdir -p "$out"
p2s=data/pose2sim/calibration/Calib_qualisys.toml
walk=data/motion/cmu/12_03_walk.bvh
hop=data/motion/cmu/131_03_start_hop_stop.bvh
stop=data/motion/cmu/131_01_start_walk_stop.bvh
female="--body makehuman --gender 0.1 --height 0.35 --weight 0.4"
male="--body makehuman --gender 0.9 --height 0.75 --weight 0.65 --muscle 0.7"
none=""
ring="--ring 6 --radius 3.5"
# name | clip | body | rig | mask noise | first frame; 45 frames at 30 fps from the first frame
# (10: after the T-pose; the hop's flight is at frames 199-208)
while read -r name clip body rig noise first; do
  [ -z "$name" ] && continue
  eval "body_args=\$$body"
  if [ "$rig" = ring ]; then rig_args=$ring; else rig_args="--calibration $p2s --scale 0.5"; fi
  $mocap render --out "$out/$name" --force --clip "${!clip}" $body_args $rig_args \
    --first "$first" --frames 45 --mask-noise "$noise" --seed 7
done <<'LIST'
walk_ring6_mean_clean         walk none   ring 0 10
walk_ring6_mean_noisy         walk none   ring 2 10
hop_ring6_female_clean        hop  female ring 0 10
hop_flight_ring6_female_noisy hop  female ring 2 180
stop_ring6_male_clean         stop male   ring 0 10
stop_ring6_female_noisy       stop female ring 2 10
walk_p2s_female_clean         walk female p2s  0 10
walk_p2s_male_noisy           walk male   p2s  2 10
hop_p2s_mean_clean            hop  none   p2s  0 10
LIST
echo "make_benchmark: sequences in $out"
