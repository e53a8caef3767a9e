#!/usr/bin/env bash
# Configures and builds magcal into build/ (or $MAGCAL_BUILD_DIR). Extra
# arguments go to the configure step, e.g. -DMAGCAL_SANITIZE=ON.
# MAGCAL_TARGETS="magcal_cli ..." builds only those targets (default: all).
set -euo pipefail
cd "$(dirname "$0")/.."
build="${MAGCAL_BUILD_DIR:-build}"
gen=(); command -v ninja >/dev/null && gen=(-G Ninja)
if [ ! -f "$build/CMakeCache.txt" ]; then
  cmake -S . -B "$build" "${gen[@]}" -DCMAKE_BUILD_TYPE="${MAGCAL_BUILD_TYPE:-Release}" "$@"
elif (($#)); then
  cmake -S . -B "$build" "$@"
fi
targets=(); for t in ${MAGCAL_TARGETS:-}; do targets+=(--target "$t"); done
cmake --build "$build" -j "${MAGCAL_JOBS:-2}" "${targets[@]}"
