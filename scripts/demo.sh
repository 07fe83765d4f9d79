#!/usr/bin/env bash
# Builds haze and runs the quick-start experiment (configs/experiments/quickstart.json: volpath against
# bdpt at equal time on a dense sphere behind glass, measured against a cached reference); prints where
# its report is. About a minute on 2 cores the first time, half that once the reference is cached.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh release
out="${HAZE_DEMO_OUT:-out/quickstart}"
# --resume: a second demo run keeps the finished jobs (delete the folder to render them again).
build/bin/haze run configs/experiments/quickstart.json --resume -o "$out"
echo
echo "report: $(cd "$out" && pwd)/report.html  (results.json, per-job EXR/PNG/JSON beside it)"
