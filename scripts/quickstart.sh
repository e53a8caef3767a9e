#!/usr/bin/env bash
# Quick start: installs what is missing, builds only the CLI (build/bin/magcal;
# not the tests, benchmarks or examples) and runs the main job on the bundled
# sample. scripts/test.sh then builds and runs the tests.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/deps.sh
MAGCAL_TARGETS=magcal_cli scripts/build.sh
magcal="${MAGCAL_BUILD_DIR:-build}/bin/magcal"
out="${MAGCAL_BUILD_DIR:-build}/quickstart"
echo
echo "== magcal calibrate: fit a calibration from the bundled 60 s dangling-hand walk"
mkdir -p "$out"
"$magcal" calibrate data/samples/dangling_walk.csv -o "$out/params.json"
echo
echo "== magcal heading: calibrated vs raw heading against the reference"
"$magcal" heading data/samples/dangling_walk.csv --params "$out/params.json" -o "$out/trace.csv"
echo
echo "The CLI is $magcal (magcal --help lists the subcommands). Next: scripts/test.sh builds and runs the tests."
