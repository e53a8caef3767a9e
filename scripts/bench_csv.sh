#!/usr/bin/env bash
# Measures the CSV/log readers' throughput and peak memory on a generated log of
# MB megabytes (default 200): scripts/bench_csv.sh [MB]
set -euo pipefail
cd "$(dirname "$0")/.."
out="${MAGCAL_BUILD_DIR:-build}/bench_csv_throughput"
mkdir -p "$(dirname "$out")"
g++ -std=c++17 -O2 -DNDEBUG -Iapps/magcal -Iinclude -I/usr/include/eigen3 \
  bench/csv_throughput.cpp apps/magcal/csv_reader.cpp apps/magcal/log_reader.cpp \
  apps/magcal/log_options.cpp -o "$out"
"$out" "${1:-200}" "${TMPDIR:-/tmp}/magcal_bench_log_$$.csv"
