// Test helper: the default body (mannequin) and the committed pose prior, built / loaded once per
// test executable.
#pragma once
#include <string>

#include "longmotion/mannequin.h"
#include "longmotion/pose_prior.h"

namespace testing_models {

inline const lm::BodyModel& mannequin() {
  static const lm::BodyModel m = lm::buildMannequin();
  return m;
}

/// models/pose_prior.safetensors of the source tree (LM_SOURCE_DIR).
inline const lm::PosePrior& committedPrior() {
  static const lm::PosePrior* p = [] {
    auto* q = new lm::PosePrior();
    q->load(std::string(LM_SOURCE_DIR) + "/models/pose_prior.safetensors");
    return q;
  }();
  return *p;
}

}  // namespace testing_models
