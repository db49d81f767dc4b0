#!/usr/bin/env bash
# The main job on the shipped default data: installs, builds, then
#  1. `mocap demo`: the default body built, posed and written as meshes (out/demo/);
#  2. the real four-camera recording (data/pose2sim/balancing, 100 frames at 60 fps): silhouettes
#     from its videos (out/demo/balancing_masks, with a contact sheet), tracked
#     (out/demo/balancing_track), drawn over the videos (overlay/ with a mosaic PNG of frame 50),
#     plotted (plots/) and exported to BVH, glTF and TRC; then tracked again on three cameras
#     with cam04 held out, which measures the fit on a camera it did not see
#     (out/demo/balancing_holdout/summary.json "holdout");
#  3. the accuracy check on a synthetic sequence made from the shipped assets: the CMU walk
#     rendered through a six-camera ring (out/demo/walk), tracked and scored against its
#     ground truth.
#   Usage: scripts/demo.sh [output folder, default out/demo]
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
out=${1:-out/demo}
mocap=build/app/mocap
$mocap demo --out "$out"

recording=data/pose2sim/balancing
rm -rf "$out/balancing_masks" "$out/balancing_track" "$out/balancing_holdout"
$mocap silhouettes "$recording" --out "$out/balancing_masks" --working-scale 0.5
$mocap track "$recording" --masks "$out/balancing_masks" --out "$out/balancing_track"
$mocap overlay "$out/balancing_track" "$recording" --png 50
$mocap plot "$out/balancing_track"
for format in bvh glb trc; do $mocap export "$out/balancing_track" --format $format; done
$mocap track "$recording" --masks "$out/balancing_masks" --out "$out/balancing_holdout" --holdout cam04

$mocap render --out "$out/walk" --force --ring 6 --radius 3.5 --first 10 --frames 30 --sheet "$out/walk_sheet.png"
rm -rf "$out/walk_track"
$mocap track "$out/walk" --out "$out/walk_track" --overlay "$out/walk_track/overlays"
$mocap eval "$out/walk_track" --groundtruth "$out/walk"
