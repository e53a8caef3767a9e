#!/usr/bin/env bash
# Measures the CSV/log readers' throughput and peak memory on a generated log of
# MB megabytes (default 200): scripts/bench_csv.sh [MB]
set -euo pipefail
cd "$(dirname "$0")/.."
build="${MAGCAL_BUILD_DIR:-build}"
cmake --build "$build" --target bench_csv_throughput
out="$build/bench/bench_csv_throughput"
"$out" "${1:-200}" "${TMPDIR:-/tmp}/magcal_bench_log_$$.csv"
