#!/usr/bin/env bash
# Regenerates data/makehuman/makehuman.pack (and the copied poses and licences) from the
# original MakeHuman assets.
#   Usage: scripts/pack_makehuman.sh [asset folder, default ../shared/data/makehuman]
set -euo pipefail
cd "$(dirname "$0")/.."
assets=${1:-../shared/data/makehuman}
[ -f build/app/mocap ] || scripts/setup.sh
build/app/mocap makehuman-pack --assets "$assets" --out data/makehuman/makehuman.pack
mkdir -p data/makehuman/poses
cp "$assets"/poses/*.bvh data/makehuman/poses/
cp "$assets"/LICENSE.md "$assets"/LICENSE.ASSETS.md "$assets"/rigs/LICENSE.mpfb2.md data/makehuman/
chmod 644 data/makehuman/poses/* data/makehuman/*.md
