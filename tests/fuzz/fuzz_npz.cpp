// libFuzzer target: .npz archives (zip, stored / deflate, ZIP64) and their .npy members (readNpzBytes).
#include <cstdint>
#include <vector>

#include "longmotion/npz.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const auto arrays = lm::readNpzBytes(std::vector<uint8_t>(data, data + size), "fuzz.npz");
    double sum = 0;
    for (const auto& [k, a] : arrays)
      if (!a.data.empty()) sum += a.data.front() + a.data.back();
    (void)sum;
  } catch (const lm::Error&) {
  }
  return 0;
}
