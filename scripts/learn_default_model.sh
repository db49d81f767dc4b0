#!/usr/bin/env bash
# Reproduces data/models/default.mbm from the shipped assets: the seed-sized MakeHuman scan
# corpus (synth-scans defaults, seed 1), then `mocap learn` on 100 subjects with the last 11
# held out and fitted with fit-scan. About 4.5–5.5 minutes on 2 cores (270 and 327 s measured).
#   Usage: scripts/learn_default_model.sh [work folder, default out/default_model]
set -euo pipefail
cd "$(dirname "$0")/.."
work=${1:-out/default_model}
[ -f build/app/mocap ] || scripts/setup.sh
build/app/mocap synth-scans --out "$work/corpus" --force
build/app/mocap learn --corpus "$work/corpus" --out "$work/default.mbm" --holdout 11 \
  --report "$work/default.report.json"
mkdir -p data/models
cp "$work/default.mbm" data/models/default.mbm
cp "$work/default.report.json" data/models/default.report.json
echo "learn_default_model: wrote data/models/default.mbm"
