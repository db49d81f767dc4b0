#!/usr/bin/env bash
# Copies the Pose2Sim demo recording (BSD-3, ../shared/data/pose2sim) into the project's
# DESIGN.md sequence layout under data/pose2sim/: one sequence per trial (balancing, static)
# with calibration.toml (the laboratory's Qualisys calibration converted by `mocap calib
# convert`, which keeps its plain distortion coefficients and names the cameras after the videos),
# videos/, background/ plates (the extrinsics stills, where the platform is empty, as JPEG)
# and sequence.json. The result is committed; this script documents how it was made.
#   Usage: scripts/prepare_pose2sim.sh [path to ../shared/data/pose2sim]
set -euo pipefail
cd "$(dirname "$0")/.."
source_dir=${1:-../shared/data/pose2sim}
target=data/pose2sim
command -v ffmpeg > /dev/null || { echo "prepare_pose2sim: needs ffmpeg (apt-get install ffmpeg)" >&2; exit 1; }
[ -x build/app/mocap ] || { echo "prepare_pose2sim: build first (scripts/setup.sh)" >&2; exit 1; }
cp "$source_dir/LICENSE" "$target/LICENSE"
for trial in balancing static; do
  out=$target/$trial
  rm -rf "$out.partial"
  mkdir -p "$out.partial/videos" "$out.partial/background"
  cp "$source_dir/$trial/videos/"cam0?.mp4 "$out.partial/videos/"
  build/app/mocap calib convert "$source_dir/calibration/Calib.qca.txt" "$out.partial/calibration.toml" > /dev/null
  for camera in cam01 cam02 cam03 cam04; do
    ffmpeg -loglevel error -y -i "$source_dir/calibration/extrinsics/${camera}_ext.png" -q:v 2 "$out.partial/background/$camera.jpg"
  done
  cat > "$out.partial/sequence.json" <<JSON
{"fps": 60, "world_up": [0, 0, 1],
 "source": "Pose2Sim demo, trial $trial (Universite Gustave Eiffel, BSD-3-Clause, see ../LICENSE); background plates from the calibration's extrinsics stills"}
JSON
  rm -rf "$out"
  mv "$out.partial" "$out"
done
du -sh "$target"/*
