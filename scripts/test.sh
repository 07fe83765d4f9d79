#!/usr/bin/env bash
# Builds haze and runs every test: the release suite, then the same suite
# under AddressSanitizer + UndefinedBehaviorSanitizer (set HAZE_SKIP_ASAN=1
# to skip it; it leaves out the longest statistical cross-checks unless
# HAZE_ASAN_FULL=1), then the flow-graph and thread-count tests under
# ThreadSanitizer (ctest --preset tsan, suppressions in tests/tsan.supp;
# HAZE_SKIP_TSAN=1 skips it), then a short libFuzzer run of the loaders
# (scripts/fuzz.sh; HAZE_SKIP_FUZZ=1 skips it, HAZE_FUZZ_SECONDS sets its
# length, default 45 s per target). The release and ASan suites include the
# Slurm cluster test (tests/slurm/; root, Slurm from setup.sh). Exit code =
# result.
set -euo pipefail
cd "$(dirname "$0")/.."
jobs="$(nproc)"
# setup.sh installs Slurm, so its cluster test must run, not skip (tests/slurm/).
export HAZE_REQUIRE_SLURM="${HAZE_REQUIRE_SLURM:-1}"
# The disk-full tests mount a tiny tmpfs in a private mount namespace
# (unshare -rm); where that works, as here, they must run, not skip.
export HAZE_REQUIRE_DISKFULL="${HAZE_REQUIRE_DISKFULL:-1}"

scripts/setup.sh release
ctest --preset release -j "$jobs" --timeout 900

# Under ASan the long statistical cross-checks (many passes of code the
# shorter tests also run) are left out: they take half the sanitizer run,
# and the release suite above already ran them. HAZE_ASAN_FULL=1 keeps them.
asan_heavy='^(MsBoundary\.(MsLayerMatches|HalfspaceMsLayer).*|PublishedCases/RadianceCases\..*|VrlMs\.OrdersAboveTwo.*|UpbpMs\.OrdersAboveTwo.*|Vrl\.AgreesWith(BdptPerOrderUnderAPointLight|VolPathPerOrder)BehindGlass)$'
if [ "${HAZE_SKIP_ASAN:-0}" != "1" ]; then
  scripts/setup.sh asan
  if [ "${HAZE_ASAN_FULL:-0}" = "1" ]; then
    ctest --preset asan -j "$jobs" --timeout 1800
  else
    ctest --preset asan -j "$jobs" --timeout 1800 -E "$asan_heavy"
  fi
fi

if [ "${HAZE_SKIP_TSAN:-0}" != "1" ]; then
  scripts/setup.sh tsan
  ctest --preset tsan -j "$jobs" --timeout 1800
fi

if [ "${HAZE_SKIP_FUZZ:-0}" != "1" ]; then
  scripts/fuzz.sh
fi
