#!/usr/bin/env bash
# Installs what haze needs (Debian packages) and builds it.
#   scripts/setup.sh            release build in build/ (binary build/bin/haze)
#   scripts/setup.sh asan       ASan + UBSan build in build-asan/
#   scripts/setup.sh fuzz       libFuzzer targets (clang, ASan + UBSan) in build-fuzz/
#   scripts/setup.sh tsan       ThreadSanitizer build in build-tsan/: first oneTBB from
#                               Debian's source with TSan (below), then only haze and the
#                               unit and physics tests (what ctest --preset tsan runs)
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

jobs="${HAZE_BUILD_JOBS:-$(nproc)}"

# ThreadSanitizer sees synchronisation only in code built with it, and Debian's
# libtbb is not: every hand-over between oneTBB tasks (spawn, the flow graph's
# queues, wait_for_all) would be reported as a race on haze's own data. So the
# tsan preset links a libtbb built with -fsanitize=thread from Debian's source
# of the installed libtbb-dev, in build-tsan/onetbb/ (CMakeLists.txt,
# HAZE_TSAN_TBB_PREFIX). The source comes through apt with a private state
# directory and the machine's own Debian sources turned into deb-src: the
# system's apt configuration is left alone. No tbbmalloc (libtbb then allocates
# with malloc, which TSan sees) and no tbbbind (hwloc).
build_tsan_onetbb() {
  local prefix="$PWD/build-tsan/onetbb" work="$PWD/build-tsan/onetbb-work" pkg version
  pkg="$(dpkg-query -W -f='${source:Package}' libtbb-dev)"
  version="$(dpkg-query -W -f='${source:Version}' libtbb-dev)"
  if [ "$(cat "$prefix/VERSION" 2>/dev/null)" = "$pkg $version" ]; then return; fi
  echo "setup: building $pkg $version with ThreadSanitizer in build-tsan/onetbb (source and logs in build-tsan/onetbb-work)"
  rm -rf "$prefix" "$work"
  mkdir -p "$work/apt/lists/partial" "$work/apt/cache/archives/partial" "$work/apt/sources.list.d" "$work/src"
  local f
  for f in /etc/apt/sources.list.d/*.sources; do
    if [ -e "$f" ]; then sed -E 's/^Types:.*/Types: deb-src/' "$f" >"$work/apt/sources.list.d/${f##*/}"; fi
  done
  : >"$work/apt/sources.list"
  for f in /etc/apt/sources.list /etc/apt/sources.list.d/*.list; do
    if [ -e "$f" ]; then sed -nE 's/^deb[[:space:]]+/deb-src /p' "$f" >>"$work/apt/sources.list"; fi
  done
  local apt=(apt-get -q -o Dir::Etc::SourceList="$work/apt/sources.list"
             -o Dir::Etc::SourceParts="$work/apt/sources.list.d" -o Dir::State::Lists="$work/apt/lists"
             -o Dir::Cache="$work/apt/cache" -o APT::Sandbox::User="$(id -un)")
  # A source without deb-src (a third-party repository) fails here; apt-get source says if it mattered.
  "${apt[@]}" update >"$work/apt.log" 2>&1 || true
  (cd "$work/src" && { "${apt[@]}" source "$pkg=$version" || "${apt[@]}" source "$pkg"; }) >>"$work/apt.log" 2>&1 ||
    { cat "$work/apt.log" >&2; echo "setup: could not get the source of $pkg" >&2; exit 1; }
  local src
  src="$(find "$work/src" -mindepth 1 -maxdepth 1 -type d -name "$pkg-*" | head -n 1)"
  cmake -S "$src" -B "$work/build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_INSTALL_PREFIX="$prefix" \
    -DTBB_SANITIZE=thread -DTBB_TEST=OFF -DTBB_EXAMPLES=OFF -DTBB_STRICT=OFF -DTBB_ENABLE_IPO=OFF \
    -DTBBMALLOC_BUILD=OFF -DTBB_DISABLE_HWLOC_AUTOMATIC_SEARCH=ON >"$work/build.log" 2>&1 &&
    cmake --build "$work/build" -j "$jobs" >>"$work/build.log" 2>&1 &&
    cmake --install "$work/build" >>"$work/build.log" 2>&1 ||
    { tail -n 30 "$work/build.log" >&2; echo "setup: building $pkg with TSan failed" >&2; exit 1; }
  echo "$pkg $version" >"$prefix/VERSION"
  rm -rf "$work/apt" "$work/build"  # the source stays: TSan's reports point into it
}
if [ "$preset" = tsan ]; then build_tsan_onetbb; fi

cmake --preset "$preset" >/dev/null
cmake --build --preset "$preset" -j "$jobs"
