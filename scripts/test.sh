#!/usr/bin/env bash
# Builds haze and runs every test: the release suite, then the same suite
# under AddressSanitizer + UndefinedBehaviorSanitizer (set HAZE_SKIP_ASAN=1
# to skip the second). Exit code = result.
set -euo pipefail
cd "$(dirname "$0")/.."
jobs="$(nproc)"

scripts/setup.sh release
ctest --preset release -j "$jobs" --timeout 900

if [ "${HAZE_SKIP_ASAN:-0}" != "1" ]; then
  scripts/setup.sh asan
  ctest --preset asan -j "$jobs" --timeout 1800
fi
