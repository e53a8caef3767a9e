#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/) with clang into build-fuzz/ (or
# $MAGCAL_FUZZ_BUILD_DIR) and runs each for ${MAGCAL_FUZZ_SECONDS:-60} s on a
# fresh copy of its seed corpus (fuzz/corpus/*), both at once (one core each).
# Exits non-zero if any run reports a crash, a leak, undefined behaviour, a
# violated property, a timeout (> 5 s for one input) or running out of memory;
# the offending input is left in build-fuzz/artifacts/ and the log is printed.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/deps.sh --fuzz
build="${MAGCAL_FUZZ_BUILD_DIR:-build-fuzz}"
seconds="${MAGCAL_FUZZ_SECONDS:-60}"
gen=(); command -v ninja >/dev/null && gen=(-G Ninja)
if [ ! -f "$build/CMakeCache.txt" ]; then
  CC=clang CXX=clang++ cmake -S . -B "$build" "${gen[@]}" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DMAGCAL_FUZZ=ON -DMAGCAL_BUILD_APPS=OFF -DMAGCAL_BUILD_TESTS=OFF -DMAGCAL_BUILD_BENCH=OFF
fi
cmake --build "$build" -j "${MAGCAL_JOBS:-2}" --target fuzz_csv_reader fuzz_params

export ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
rm -rf "$build/run" "$build/artifacts"
mkdir -p "$build/artifacts"
pids=()
for t in csv:fuzz_csv_reader params:fuzz_params; do
  corpus="${t%%:*}" target="${t#*:}"
  mkdir -p "$build/run/$corpus"
  cp fuzz/corpus/"$corpus"/* "$build/run/$corpus/"
  echo "== fuzz: $target for ${seconds} s"
  "$build/fuzz/$target" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=5 \
    -print_final_stats=1 -artifact_prefix="$build/artifacts/$target-" "$build/run/$corpus" \
    >"$build/run/$target.log" 2>&1 &
  pids+=("$!:$target")
done
failed=0
for p in "${pids[@]}"; do
  pid="${p%%:*}" target="${p#*:}" rc=0
  wait "$pid" || rc=$?
  log="$build/run/$target.log"
  if ((rc != 0)) || grep -qE "ERROR: (AddressSanitizer|LeakSanitizer|libFuzzer)|runtime error:|property violated" "$log"; then
    echo "== fuzz: $target FAILED (exit $rc); log:"
    tail -n 60 "$log"
    ls -l "$build/artifacts"
    failed=1
  else
    echo "== fuzz: $target ok: $(grep -E '^stat::number_of_executed_units' "$log" | awk '{print $2}') inputs, no crash, leak or UB"
  fi
done
exit "$failed"
