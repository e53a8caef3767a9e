#!/usr/bin/env bash
# Quick start: installs what is missing, builds, and runs the main job on the
# bundled sample.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/deps.sh
scripts/build.sh
echo
echo "== magcal field at a sample location (Calgary, 2026-06-01, WMM2025)"
build/apps/magcal/magcal field --lat 51.08 --lon -114.13 --alt 1100 --date 2026-06-01
