#!/usr/bin/env bash
# Runs every test: the Boost.Test suites through CTest (native), then the WebAssembly build.
set -euo pipefail
cd "$(dirname "$0")/.."
export NODE_PATH=/usr/share/nodejs
(cd build && ctest --output-on-failure -j "$(nproc)")
# The core must keep compiling to WebAssembly (toolchain.md: emcmake, staged headers, -msimd128).
if [ ! -f build-wasm/build.ninja ]; then
  emcmake cmake -S . -B build-wasm -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
fi
cmake --build build-wasm -j "$(nproc)"
node --test wasm/tests/*.test.mjs tests/js/*.test.mjs web/tests/*.test.mjs
