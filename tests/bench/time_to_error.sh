#!/usr/bin/env bash
# Equal-error benchmark: the render time an integrator needs to reach a
# target relMSE against a long reference, measured on this machine in one
# run (compare the printed times as ratios; the machine is shared).
#
#   tests/bench/time_to_error.sh SCENE INTEGRATOR [--ref-integrator NAME]
#       [--ref-seconds S] [--target E] [--set key=value ...]
#
# The reference renders for S seconds (default 240) with the reference
# integrator (default: the one under test); then the integrator under test
# renders for 2, 4, 8 and 16 s with other seeds and `haze diff` gives the
# relMSE of each. An unbiased estimator's error falls as c / T, and the
# reference adds its own c_ref / S; both are fitted per budget
#   c = relMSE(T) / (1/T + 1/S)   (same integrator for both)
# and the time to the target is c / E. With a different reference
# integrator the reference term is left in (keep S long).
# Results go to out/bench/time_to_error/<scene>-<integrator>/.
set -euo pipefail
cd "$(dirname "$0")/../.."
haze=build/bin/haze
[[ -x $haze ]] || { echo "build first: scripts/setup.sh" >&2; exit 2; }
(($# >= 2)) || { sed -n '2,20p' "$0" >&2; exit 2; }
scene=$1 integrator=$2
shift 2
ref_integrator=$integrator ref_seconds=240 target=1e-2
sets=()
while (($#)); do
  case $1 in
    --ref-integrator) ref_integrator=$2; shift 2 ;;
    --ref-seconds) ref_seconds=$2; shift 2 ;;
    --target) target=$2; shift 2 ;;
    --set) sets+=(--set "$2"); shift 2 ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
done
name=$(basename "$scene" .json)
out=out/bench/time_to_error/$name-$integrator
mkdir -p "$out"
ref=$out/reference-$ref_integrator.exr
echo "reference: $ref_integrator, ${ref_seconds} s -> $ref"
$haze render "$scene" -i "$ref_integrator" "${sets[@]}" --time "$ref_seconds" --seed 1 -o "$ref" -q >/dev/null
same=$([[ $ref_integrator == "$integrator" ]] && echo 1 || echo 0)
printf '%-10s %8s %12s %12s %14s\n' integrator seconds passes relMSE "time_to_${target}"
fits=()
for seconds in 2 4 8 16; do
  img=$out/$integrator-$seconds.exr
  line=$($haze render "$scene" -i "$integrator" "${sets[@]}" --time "$seconds" --seed $((100 + seconds)) -o "$img" -q)
  passes=$(sed -n 's/.*(\([0-9]*\) passes.*/\1/p' <<<"$line")
  rel=$($haze diff "$img" "$ref" | sed -n 's/.*relMSE \([^ ]*\).*/\1/p')
  t=$(awk -v r="$rel" -v T="$seconds" -v S="$ref_seconds" -v same="$same" -v e="$target" \
    'BEGIN { c = r / (1 / T + (same ? 1 / S : 0)); printf "%.4g", c / e }')
  fits+=("$t")
  printf '%-10s %8s %12s %12s %14s\n' "$integrator" "$seconds" "$passes" "$rel" "$t"
done
printf '%s\n' "${fits[@]}" | sort -g | awk '{ v[NR] = $1 } END { printf "median time to relMSE %s: %.4g s\n", "'"$target"'", (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'
