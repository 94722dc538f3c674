// longmotion — stage checksums for comparing two builds (native vs wasm, two machines).
//
// With tracing on (the CLI: environment LONGMOTION_TRACE=1; the JS API: create({ trace: true })),
// the synthesizer prints one line per stage to stderr: "trace <stage> n=<count> fnv=<hash>", the
// FNV-1a hash of the stage's float32 bits. Two builds that print the same lines computed the same
// bits up to that stage; the first line that differs names the stage that diverged. Off by
// default; costs nothing when off.
#pragma once
#include <cstddef>

namespace lm {

/// Turns tracing on or off (process-wide; not thread-safe to flip while synthesizing).
void setTraceEnabled(bool on);
bool traceEnabled();
/// Prints the checksum line for n floats at p when tracing is on.
void trace(const char* stage, const float* p, std::size_t n);

}  // namespace lm
