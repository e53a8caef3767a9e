#!/usr/bin/env bash
# Installs the Debian packages magcal needs, only those that are missing.
# With --fuzz also clang and its libFuzzer/sanitizer runtimes (scripts/fuzz.sh).
set -euo pipefail
pkgs=(cmake ninja-build g++ libeigen3-dev libgeographiclib-dev libcli11-dev catch2
      nlohmann-json3-dev libbenchmark-dev doxygen python3 python3-jsonschema librsvg2-bin)
if [ "${1:-}" = "--fuzz" ]; then pkgs+=(clang libclang-rt-14-dev); fi
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "magcal: installing missing packages: ${missing[*]}"
  sudo=""; [ "$(id -u)" = 0 ] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
