#!/usr/bin/env bash
# Compile-time benchmark. Prints a markdown table (docs/performance.md):
#   - bench/compile_unit.cpp (includes <magcal/magcal.hpp>, calls the online
#     calibrator and the batch verdict) compiled at -O2, header-only and with the
#     precompiled instances (-DMAGCAL_PRECOMPILED, magcal::precompiled): wall time
#     and peak memory of the compiler, then linked against the library;
#   - with --project: a clean build of the whole project (CLI, library instances,
#     tests, examples, benchmarks; Release, no ccache) in a scratch directory, its
#     CPU time (user + sys) and its ten costliest files.
#     scripts/bench_compile.sh [--project]
# Timings on a shared 2-core machine are noisy: compare rows of one run.
set -euo pipefail
cd "$(dirname "$0")/.."
build="${MAGCAL_BUILD_DIR:-build}"
cxx="${CXX:-c++}"
eigen=$(pkg-config --cflags eigen3 2>/dev/null || echo -I/usr/include/eigen3)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
[ -f "$build/CMakeCache.txt" ] || cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j2 --target magcal_precompiled >/dev/null
# The build's own libraries, not the package tests' installed copies (tests/package_*).
lib=$(find "$build" -name 'libmagcal_precompiled.a' -not -path '*/package_*' | head -n 1)
lib_double=$(find "$build" -name 'libmagcal_precompiled_double.a' -not -path '*/package_*' | head -n 1)

measure() {  # label, extra flags...: compiles bench/compile_unit.cpp, prints a table row
  local label=$1; shift
  /usr/bin/time -f "%e %M" -o "$tmp/time" "$cxx" -std=c++17 -O2 -Iinclude $eigen "$@" \
    -c bench/compile_unit.cpp -o "$tmp/unit.o"
  read -r wall kb <"$tmp/time"
  printf '| %s | %.1f s | %d MB |\n' "$label" "$wall" $((kb / 1024))
}

echo "| bench/compile_unit.cpp at -O2 ($("$cxx" --version | head -n 1)) | compile | peak memory |"
echo "|---|---:|---:|"
measure "header-only"
measure "precompiled (-DMAGCAL_PRECOMPILED)" -DMAGCAL_PRECOMPILED
"$cxx" "$tmp/unit.o" "$lib" "$lib_double" -lGeographicLib -o "$tmp/unit"
"$tmp/unit" || [ $? -le 3 ]  # links and runs: the library holds every instance the unit calls

if [ "${1:-}" = "--project" ]; then
  gen=(); command -v ninja >/dev/null && gen=(-G Ninja)
  cmake -S . -B "$tmp/project" "${gen[@]}" -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER_LAUNCHER= >/dev/null
  /usr/bin/time -f "%e %U %S" -o "$tmp/ptime" cmake --build "$tmp/project" -j2 >/dev/null
  read -r wall user sys <"$tmp/ptime"
  echo
  echo "| clean build of the whole project (Release, -j2) | wall | CPU (user + sys) |"
  echo "|---|---:|---:|"
  printf '| everything (CLI, instances, tests, examples, benchmarks) | %.0f s | %.1f min |\n' "$wall" \
    "$(echo "($user + $sys) / 60" | bc -l)"
  if [ -f "$tmp/project/.ninja_log" ]; then
    echo
    echo "| part (ninja log: compile time summed over its files) | compile |"
    echo "|---|---:|"
    awk -F'\t' 'NR > 1 && $4 ~ /\.o$/ {
        p = "other"
        if ($4 ~ /^CMakeFiles\/magcal_precompiled/) p = "instances (src/)"
        else if ($4 ~ /^apps\//) p = "CLI (apps/)"
        else if ($4 ~ /^tests\//) p = "tests"
        else if ($4 ~ /^examples\//) p = "examples"
        else if ($4 ~ /^bench\//) p = "benchmarks"
        t[p] += $2 - $1 }
      END { for (p in t) printf "| %s | %.0f s |\n", p, t[p] / 1000 }' "$tmp/project/.ninja_log" | sort
    echo
    echo "| costliest files (ninja log) | compile |"
    echo "|---|---:|"
    awk -F'\t' 'NR > 1 && $4 ~ /\.o$/ { printf "%d\t%s\n", $2 - $1, $4 }' "$tmp/project/.ninja_log" |
      sort -rn | head -n 10 | while IFS=$'\t' read -r ms out; do
        name=${out##*/}; name=${name%.o}
        printf '| %s | %.1f s |\n' "$name" "$(echo "$ms / 1000" | bc -l)"
      done
  fi
fi
