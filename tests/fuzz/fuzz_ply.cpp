// libFuzzer target: scene import of .ply bytes from memory (loadSceneFromMemory). Any exception
// other than lm::Error, any sanitizer report, leak or timeout is a finding.
#include <cstdint>
#include <string>

#include "longmotion/scene.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    // a directory that does not exist: external buffer URIs cannot reach real files
    lm::Scene s = lm::loadSceneFromMemory(std::string(reinterpret_cast<const char*>(data), size),
                                          "/nonexistent-fuzz-dir/fuzz.ply");
    Eigen::Vector3f lo, hi;
    s.bounds(lo, hi);
  } catch (const lm::Error&) {
  }
  return 0;
}
