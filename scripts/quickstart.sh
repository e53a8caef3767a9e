#!/usr/bin/env bash
# Quick start: installs what is missing, builds, and runs the main job on the
# bundled sample.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/deps.sh
scripts/build.sh
echo
echo "== magcal calibrate: fit a calibration from the bundled 60 s dangling-hand walk"
mkdir -p build/quickstart
build/apps/magcal/magcal calibrate data/samples/dangling_walk.csv -o build/quickstart/params.json
echo
echo "== magcal heading: calibrated vs raw heading against the reference"
build/apps/magcal/magcal heading data/samples/dangling_walk.csv --params build/quickstart/params.json \
  -o build/quickstart/trace.csv
