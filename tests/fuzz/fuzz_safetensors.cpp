// libFuzzer target: safetensors bytes (decodeSafetensors with metadata).
#include <cstdint>
#include <map>
#include <string>

#include "longmotion/nn/safetensors.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    std::map<std::string, std::string> meta;
    const auto tensors = lm::nn::decodeSafetensors(std::string(reinterpret_cast<const char*>(data), size), "fuzz.safetensors", &meta);
    (void)tensors;
  } catch (const lm::Error&) {
  }
  return 0;
}
