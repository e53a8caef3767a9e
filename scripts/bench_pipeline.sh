#!/usr/bin/env bash
# End-to-end benchmark of the CLI (bench/pipeline.py): magcal calibrate / heading on
# simulated logs of 100k and 1M samples against the parse-only floor and a
# pandas+numpy script, and magcal field --input against GeographicLib's
# MagneticField. Prints a markdown table with ratios measured in the same run.
#     scripts/bench_pipeline.sh [--sizes 100000,1000000] [--repeat N] [--field-points N]
# pandas+numpy go into a venv under the build dir (pip; never a build dependency):
# without network the python row is skipped with a message.
set -euo pipefail
cd "$(dirname "$0")/.."
build="${MAGCAL_BUILD_DIR:-build}"
cmake --build "$build" -j2 --target magcal_cli bench_parse_only
venv="$build/pyvenv"
if [ ! -x "$venv/bin/python" ] || ! "$venv/bin/python" -c "import numpy, pandas" 2>/dev/null; then
  { python3 -m venv "$venv" && "$venv/bin/pip" install -q pandas numpy; } ||
    echo "bench: could not install pandas+numpy into $venv (the python row will be skipped)" >&2
fi
exec python3 bench/pipeline.py --build "$build" "$@"
