// Stage checksums (trace.h).
#include "longmotion/trace.h"

#include <cstdint>
#include <cstdio>
#include <cstring>

namespace lm {

namespace {
bool gTrace = false;
}

void setTraceEnabled(bool on) { gTrace = on; }
bool traceEnabled() { return gTrace; }

void trace(const char* stage, const float* p, std::size_t n) {
  if (!gTrace) return;
  std::uint64_t h = 1469598103934665603ull;  // FNV-1a, 64 bit
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t b;
    std::memcpy(&b, p + i, 4);
    for (int k = 0; k < 4; ++k) h = (h ^ ((b >> (8 * k)) & 0xffu)) * 1099511628211ull;
  }
  std::fprintf(stderr, "trace %s n=%zu fnv=%016llx\n", stage, n, static_cast<unsigned long long>(h));
}

}  // namespace lm
