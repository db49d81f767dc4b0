#!/usr/bin/env bash
# The main job on the shipped default data: installs, builds, then runs `mocap demo`.
# (Until the tracker lands, the demo builds the default body, poses it and writes meshes.)
#   Usage: scripts/demo.sh [output folder, default out/demo]
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
build/app/mocap demo --out "${1:-out/demo}"
