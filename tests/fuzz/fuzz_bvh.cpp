// libFuzzer target: BVH text (parseBvh) and forward kinematics of its first and last frame.
#include <cstdint>
#include <string>

#include "longmotion/bvh.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const lm::BvhClip clip = lm::parseBvh(std::string(reinterpret_cast<const char*>(data), size), "fuzz.bvh");
    lm::BvhPose pose;
    lm::bvhPose(clip, -1, 0.01, pose);
    lm::bvhPose(clip, 0, 0.01, pose);
    lm::bvhPose(clip, clip.numFrames() - 1, 0.01, pose);
  } catch (const lm::Error&) {
  }
  return 0;
}
