#!/usr/bin/env bash
# Runs the libFuzzer targets (tests/fuzz) one after another:
#   scripts/fuzz.sh [SECONDS_EACH=15] [BUILD_DIR=build-asan] [TARGET...]
# Each target starts from its seed corpus (<build>/fuzz-seeds/<reader>, made by our own writers)
# and grows a working corpus in OUT/fuzz-corpus/<reader>; logs go to OUT/fuzz-logs/ and crash /
# leak / timeout inputs to OUT/fuzz-artifacts/ (OUT = $LM_FUZZ_OUT, default the build directory). Fails on the first finding, printing
# the log's tail. Each target's last "#N DONE cov: ..." line is printed.
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${1:-15}
build=${2:-build-asan}
shift $(( $# > 2 ? 2 : $# ))
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(glb gltf obj ply bvh npz safetensors request)
out=${LM_FUZZ_OUT:-$build}
mkdir -p "$out/fuzz-logs" "$out/fuzz-artifacts"
for t in "${targets[@]}"; do
  exe="$build/fuzz/fuzz_$t"
  [ -x "$exe" ] || { echo "fuzz: $exe is not built (cmake -DLONGMOTION_FUZZ=ON, target fuzz)" >&2; exit 1; }
  corpus="$out/fuzz-corpus/$t"
  mkdir -p "$corpus"
  log="$out/fuzz-logs/$t.log"
  if ! nice -n 19 "$exe" -max_total_time="$secs" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
      -artifact_prefix="$out/fuzz-artifacts/$t-" "$corpus" "$build/fuzz-seeds/$t" > "$log" 2>&1; then
    echo "fuzz: $t FAILED (log $log):" >&2
    tail -40 "$log" >&2
    exit 1
  fi
  echo "fuzz $t (${secs}s): $(grep -E '^#[0-9]+[[:space:]]+DONE' "$log" | tail -1)"
done
