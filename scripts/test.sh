#!/usr/bin/env bash
# Runs the whole test suite through ctest (building first if needed).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/deps.sh
scripts/build.sh
ctest --test-dir "${MAGCAL_BUILD_DIR:-build}" --output-on-failure -j 2
