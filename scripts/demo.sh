#!/usr/bin/env bash
# Builds haze and renders the quick-start scenes; prints where the images are.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh release
out="${HAZE_DEMO_OUT:-out/demo}"
mkdir -p "$out"
for scene in translucent_sphere translucent_sphere_glass cornell_box_medium; do
  build/bin/haze render "configs/scenes/$scene.json" --integrator volpath --time "${HAZE_DEMO_SECONDS:-20}" \
    -o "$out/$scene.exr"
done
echo
echo "demo images: $(cd "$out" && pwd)/*.png (EXR with per-order layers and JSON sidecars beside them)"
