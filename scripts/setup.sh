#!/usr/bin/env bash
# Installs what haze needs (Debian packages) and builds it.
#   scripts/setup.sh            release build in build/ (binary build/bin/haze)
#   scripts/setup.sh asan       ASan + UBSan build in build-asan/
#   scripts/setup.sh fuzz       libFuzzer targets (clang, ASan + UBSan) in build-fuzz/
# Idempotent: installs only missing packages, reuses an existing build tree.
set -euo pipefail
cd "$(dirname "$0")/.."
preset="${1:-release}"

packages=(
  build-essential cmake ninja-build pkg-config
  libtbb-dev libembree-dev libopenexr-dev nlohmann-json3-dev libspdlog-dev libcli11-dev
  libstb-dev libxxhash-dev libzstd-dev libassimp-dev libgtest-dev libgmock-dev libbenchmark-dev
  chromium clang libclang-rt-14-dev
  slurm-wlm munge
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  sudo_cmd=()
  if [ "$(id -u)" -ne 0 ]; then
    command -v sudo >/dev/null || { echo "setup: need root or sudo to install: ${missing[*]}" >&2; exit 1; }
    sudo_cmd=(sudo)
  fi
  export DEBIAN_FRONTEND=noninteractive
  "${sudo_cmd[@]}" apt-get update -qq
  "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

cmake --preset "$preset" >/dev/null
jobs="${HAZE_BUILD_JOBS:-$(nproc)}"
cmake --build --preset "$preset" -j "$jobs"
