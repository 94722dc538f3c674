#!/usr/bin/env bash
# Runs every test: the Boost.Test suites through CTest (native), the Slurm array test, the WebAssembly build and the Node
# tests, then the sanitizer build (ASan + UBSan) with the whole suite again and a short run of every fuzzer.
set -euo pipefail
cd "$(dirname "$0")/.."
export NODE_PATH=/usr/share/nodejs
(cd build && ctest --output-on-failure -j "$(nproc)")
# A real single-node Slurm runs the batch array script (scripts/slurm/), one task cancelled and resubmitted.
bash scripts/test_slurm.sh
# The core must keep compiling to WebAssembly (toolchain.md: emcmake, staged headers, -msimd128).
if [ ! -f build-wasm/build.ninja ]; then
  emcmake cmake -S . -B build-wasm -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
fi
cmake --build build-wasm -j "$(nproc)"
node --test wasm/tests/*.test.mjs tests/js/*.test.mjs web/tests/*.test.mjs

# Sanitizers: everything again with clang under AddressSanitizer + UndefinedBehaviorSanitizer
# (-O1, no recovery: the first report fails the test), the whole CTest suite, then every libFuzzer
# target for 15 s from its seed corpus (scripts/fuzz.sh; seeds made by our own writers).
if [ ! -f build-asan/build.ninja ]; then
  cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only -DNDEBUG" \
    -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DLONGMOTION_FUZZ=ON >/dev/null
fi
cmake --build build-asan -j "$(nproc)"
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
(cd build-asan && ctest --output-on-failure -j "$(nproc)")
bash scripts/fuzz.sh "${LM_FUZZ_SECONDS:-15}" build-asan
