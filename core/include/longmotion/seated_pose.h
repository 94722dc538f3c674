// longmotion — seated posture: turns a fitted seated sub-goal body into the posture captured sits
// end in. The SubgoalCVAE's seated samples (trained on few sits) often stretch the legs out with
// the toes up and hold the arms out; a person sitting on a chair or sofa puts both feet flat on
// the floor in front of the knees and rests the hands on the thighs.
//
// With the pelvis, spine, head and root left as they are:
//   legs: each shin turns about its knee only (the thigh stays on the seat) until the ankle is at
//     its rest height above the floor, in front of the knee; where the floor is out of reach (a
//     bar stool) the shin hangs straight down. The foot is then laid flat (its world rotation = the
//     rest foot turned about +Y to the thigh's heading);
//   arms: each wrist goes onto its thigh, `handAlongThigh` of the way from hip to knee, `handAbove`
//     above the thigh joint line and `handOutward` to the outside, by two-bone IK
//     (shoulder–elbow–wrist, elbow direction kept); the hand follows the forearm.
// Solved with twoBoneIk (foot_lock.h); deterministic, portable math.
#pragma once
#include "longmotion/body_model.h"

namespace lm {

struct SeatedPoseOptions {
  float floorY = 0.f;
  float handAlongThigh = 0.55f;  ///< wrist target between hip (0) and knee (1)
  float handAbove = 0.09f;       ///< metres above the hip–knee line (thigh and hand thickness)
  float handOutward = 0.04f;     ///< metres to the outside of the hip–knee line
  bool legs = true, arms = true;
};

/// Rewrites the hip, knee, ankle, shoulder and elbow rotations of `p` (β = p.beta).
/// Throws lm::Error("seated pose: ...") on non-finite parameters or options.
void seatedPose(const BodyModel& model, BodyParams& p, const SeatedPoseOptions& o, BodyWorkspace& ws);

}  // namespace lm
