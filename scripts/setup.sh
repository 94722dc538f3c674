#!/usr/bin/env bash
# longmotion set-up on Debian 12: installs the Debian and npm dependencies (idempotent: only
# what is missing), then configures and builds the native CLI into build/longmotion.
set -euo pipefail
cd "$(dirname "$0")/.."

PKGS=(build-essential cmake ninja-build pkg-config libeigen3-dev libnanoflann-dev libtinygltf-dev
      nlohmann-json3-dev libboost-test-dev zlib1g-dev emscripten chromium
      clang libclang-rt-14-dev   # clang + its sanitizer/libFuzzer runtimes: build-asan
      slurm-wlm munge jq)        # scripts/test_slurm.sh: a single-node Slurm runs the batch array script
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing Debian packages: ${missing[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO=sudo
  $SUDO apt-get update -qq
  # nodejs/npm come with the machine (NodeSource); Debian's npm conflicts with it (toolchain P1).
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
command -v node >/dev/null || { echo "setup: error: node (>= 18) is required" >&2; exit 1; }

# npm: reinstall only when the lock file changed since the last install.
if [ ! -f web/node_modules/.package-lock.json ] || [ web/package-lock.json -nt web/node_modules/.package-lock.json ]; then
  echo "setup: npm ci (web/)"
  (cd web && npm ci --no-audit --no-fund --loglevel=error)
fi

export NODE_PATH=/usr/share/nodejs  # emcc -O2+ needs Debian's acorn (toolchain P2)
if [ ! -f build/build.ninja ]; then
  cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
fi
cmake --build build -j "$(nproc)"
echo "setup: ok (build/longmotion)"
