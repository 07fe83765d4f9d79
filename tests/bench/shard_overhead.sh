#!/usr/bin/env bash
# Shard overhead: configs/bench/shard-overhead.json rendered unsplit and as N
# shards (one after another, here) plus their merge; prints CPU seconds of
# the whole processes and of the renders alone (the jobs' cpu_seconds), and
# the ratios, all from this one run (the machine is shared: no lone times).
#   tests/bench/shard_overhead.sh [N=4] [HAZE=build/bin/haze]
set -euo pipefail
cd "$(dirname "$0")/../.."
n="${1:-4}"
haze="${2:-build/bin/haze}"
manifest=configs/bench/shard-overhead.json
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
export HAZE_REFERENCE_DIR="$out/refs" HAZE_CACHE_DIR="$out/tables"

cpu() {  # CPU seconds (user + sys) of a command
  local t
  t="$({ TIMEFORMAT='%U %S'; time "$@" >/dev/null 2>&1; } 2>&1 | tail -n 1)"
  awk -v t="$t" 'BEGIN { split(t, a, " "); print a[1] + a[2] }'
}
render_cpu() {  # sum of the jobs' render CPU seconds in a results.json
  python3 -c 'import json,sys; print(sum(j["cpu_seconds"] for j in json.load(open(sys.argv[1]))["jobs"]))' "$1"
}

"$haze" run "$manifest" -q -o "$out/warm" >/dev/null  # the reference, into the cache
whole=$(cpu "$haze" run "$manifest" -q -o "$out/whole")
shards=0
for ((i = 0; i < n; i++)); do
  s=$(cpu "$haze" run "$manifest" -q -o "$out/split" --shard "$i/$n" --split passes)
  shards=$(awk -v a="$shards" -v b="$s" 'BEGIN { print a + b }')
done
merge=$(cpu "$haze" merge -q "$out/split")
rw=$(render_cpu "$out/whole/results.json")
rs=$(render_cpu "$out/split/results.json")
awk -v w="$whole" -v s="$shards" -v m="$merge" -v rw="$rw" -v rs="$rs" -v n="$n" 'BEGIN {
  printf "processes: unsplit %.2f s CPU; %d shards %.2f s + merge %.2f s = %.2f s: ratio %.3f\n", w, n, s, m, s + m, (s + m) / w
  printf "renders:   unsplit %.2f s CPU; %d shards %.2f s: ratio %.3f\n", rw, n, rs, rs / rw
}'
