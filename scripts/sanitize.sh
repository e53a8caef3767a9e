#!/usr/bin/env bash
# Builds the whole project with AddressSanitizer + UndefinedBehaviorSanitizer
# (clang, -O1, line tables only) into build-asan/ (or $MAGCAL_ASAN_BUILD_DIR)
# and runs the whole test suite on it. Any sanitizer report aborts the test
# that triggered it, so ctest fails. clang at -O1 is used because it compiles
# the Eigen-heavy files about twice as fast as GCC under the sanitizers and
# keeps the suite's run time near the Release build's.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/deps.sh --fuzz
build="${MAGCAL_ASAN_BUILD_DIR:-build-asan}"
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:detect_stack_use_after_return=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
MAGCAL_BUILD_DIR="$build" MAGCAL_BUILD_TYPE=RelWithDebInfo scripts/build.sh \
  -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only" \
  -DMAGCAL_SANITIZE=ON -DMAGCAL_BUILD_BENCH=OFF
ctest --test-dir "$build" --output-on-failure -j "${MAGCAL_JOBS:-2}"
