#!/usr/bin/env bash
# The main job on the shipped default data: installs, builds, then
#  1. `mocap demo`: the default body built, posed and written as meshes (out/demo/);
#  2. the tracking pipeline on a synthetic sequence made from the shipped assets: the CMU walk
#     rendered through a six-camera ring (out/demo/walk), tracked from its silhouettes
#     (out/demo/walk_track, with overlays) and scored against its ground truth.
# Tracking the shipped real recording needs silhouettes from video, which are not there yet.
#   Usage: scripts/demo.sh [output folder, default out/demo]
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
out=${1:-out/demo}
mocap=build/app/mocap
$mocap demo --out "$out"
$mocap render --out "$out/walk" --force --ring 6 --radius 3.5 --first 10 --frames 30 --sheet "$out/walk_sheet.png"
rm -rf "$out/walk_track"
$mocap track "$out/walk" --out "$out/walk_track" --overlay "$out/walk_track/overlays"
$mocap eval "$out/walk_track" --groundtruth "$out/walk"
