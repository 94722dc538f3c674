// libFuzzer target: synthesis request JSON (parseRequestJson, which ends with validateRequest).
#include <cstdint>
#include <string>

#include "longmotion/request_json.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const lm::RequestFile rf = lm::parseRequestJson(std::string(reinterpret_cast<const char*>(data), size), "fuzz.json");
    lm::validateRequest(rf.request);
  } catch (const lm::Error&) {
  }
  return 0;
}
