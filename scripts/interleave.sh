#!/usr/bin/env bash
# Equal-time comparison of renderers on a shared, drifting machine: for each
# time budget and seed, every method runs in turn (interleaved), so a slow
# minute hits all methods alike. Prints each run's process wall time and its
# relMSE against a reference (`haze diff`), then per method the mean relMSE
# per budget and the wall time to each threshold (log-log interpolation
# between the budgets that bracket it; extrapolated from the last two when
# none does, marked "~").
#
#   scripts/interleave.sh METHODS REFERENCE.exr OUT_DIR T [T ...]
#
# METHODS: one method per line, `name=command`; {T}, {SEED} and {OUT} in
# the command become the budget in seconds, the seed and the image to write
# (an EXR that `haze diff` reads). Lines starting with # are skipped.
# Environment: SEEDS (default "1 2"), THRESHOLDS (default "1e-2 1e-3 3e-4"),
# HAZE (the haze binary for `haze diff`, default build/bin/haze).
# Example methods file: configs/bench/upbp-vs-smallupbp.methods.
set -euo pipefail
if [ $# -lt 4 ]; then
  sed -n '2,17p' "$0" | sed 's/^# \{0,1\}//'
  exit 2
fi
methods=$1 reference=$2 out=$3
shift 3
haze=${HAZE:-"$(cd "$(dirname "$0")/.." && pwd)/build/bin/haze"}
for f in "$methods" "$reference" "$haze"; do
  [ -e "$f" ] || { echo "interleave.sh: $f does not exist" >&2; exit 2; }
done
mkdir -p "$out"
results="$out/results.txt"
: > "$results"
for T in "$@"; do
  for seed in ${SEEDS:-1 2}; do
    while IFS= read -r line; do
      case "$line" in '' | '#'*) continue ;; esac
      name=${line%%=*} template=${line#*=}
      image="$out/${name}_T${T}_s${seed}.exr"
      cmd=${template//\{T\}/$T}
      cmd=${cmd//\{SEED\}/$seed}
      cmd=${cmd//\{OUT\}/$image}
      start=$(date +%s.%N)
      if ! eval "$cmd" > "$out/${name}_T${T}_s${seed}.log" 2>&1 < /dev/null; then
        echo "interleave.sh: $name failed at T=$T seed=$seed (log: $out/${name}_T${T}_s${seed}.log)" >&2
        exit 1
      fi
      end=$(date +%s.%N)
      rel=$("$haze" diff "$image" "$reference" | grep -o 'relMSE [0-9.e+-]*' | head -n 1 | cut -d' ' -f2)
      wall=$(awk -v a="$start" -v b="$end" 'BEGIN { printf "%.3f", b - a }')
      echo "$name T=$T seed=$seed wall=$wall relMSE=$rel" | tee -a "$results"
    done < "$methods"
  done
done

echo
awk -v thresholds="${THRESHOLDS:-1e-2 1e-3 3e-4}" '
  { split($2, a, "="); split($4, w, "="); split($5, r, "=");
    key = $1 SUBSEP a[2]; wall[key] += w[2]; err[key] += r[2]; n[key]++;
    if (!($1 in seen)) { seen[$1] = 1; order[++methods] = $1 }
    if (!(a[2] in has_budget)) { has_budget[a[2]] = 1; budgets[++nb] = a[2] } }
  END {
    nt = split(thresholds, th, " ");
    for (m = 1; m <= methods; ++m) {
      name = order[m]; k = 0; line = name;
      for (b = 1; b <= nb; ++b) {
        key = name SUBSEP budgets[b];
        if (!(key in n)) continue;
        ++k; t[k] = wall[key] / n[key]; e[k] = err[key] / n[key];
        line = line sprintf("  %s s: %.2e", budgets[b], e[k]);
      }
      for (i = 1; i <= nt; ++i) {
        x = th[i] + 0; found = "";
        for (j = 1; j < k && found == ""; ++j)
          if (e[j] >= x && x >= e[j + 1]) found = sprintf("%.2f s", Interp(t[j], e[j], t[j + 1], e[j + 1], x));
        if (found == "" && k >= 1 && e[1] < x) found = sprintf("< %.2f s", t[1]);
        if (found == "" && k >= 2) found = sprintf("~%.1f s", Interp(t[k - 1], e[k - 1], t[k], e[k], x));
        if (found == "") found = "n/a";
        line = line sprintf("  | to %s: %s", th[i], found);
      }
      print line;
    }
  }
  function Interp(t0, e0, t1, e1, x) { return exp(log(t0) + log(x / e0) / log(e1 / e0) * log(t1 / t0)) }
' "$results"
