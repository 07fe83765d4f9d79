#!/usr/bin/env bash
# Runs the libFuzzer targets (tests/fuzz) for SECONDS each (default 45) on the
# scene loader, the manifest loader, the table-file and the film-file (shard)
# readers, seeded from the shipped configs and the bad-input corpus. The
# grown corpus stays in build-fuzz/corpus/ between runs; a crash leaves its
# input in build-fuzz/crashes/ (add it to tests/data/bad/ once fixed) and fails.
#   scripts/fuzz.sh [SECONDS]      e.g. scripts/fuzz.sh 3600 for a long run
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-${HAZE_FUZZ_SECONDS:-45}}"
scripts/setup.sh fuzz
mkdir -p build-fuzz/crashes
declare -A seeds=(
  [scene_fuzz]="configs/scenes tests/data/bad/scenes"
  [manifest_fuzz]="configs/experiments configs/nightly tests/data/bad/manifests"
  [table_file_fuzz]="tests/data/tables tests/data/bad/tables"
  [film_file_fuzz]="tests/data/films"
)
for target in scene_fuzz manifest_fuzz table_file_fuzz film_file_fuzz; do
  corpus="build-fuzz/corpus/$target"
  mkdir -p "$corpus"
  echo "fuzz: $target for ${seconds}s"
  log="build-fuzz/$target.log"
  rc=0
  # shellcheck disable=SC2086
  build-fuzz/bin/$target -max_total_time="$seconds" -timeout=20 -rss_limit_mb=4096 -print_final_stats=1 \
    -artifact_prefix=build-fuzz/crashes/$target- "$corpus" ${seeds[$target]} >"$log" 2>&1 || rc=$?
  grep -E "^(Done|SUMMARY|stat::number_of_executed_units|stat::new_units_added)|ERROR" "$log" || true
  if [ "$rc" -ne 0 ]; then
    tail -40 "$log" >&2
    echo "fuzz: $target failed (exit $rc); its input is in build-fuzz/crashes/, the log in $log" >&2
    exit 1
  fi
done
