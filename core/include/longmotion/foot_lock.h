// longmotion — foot-lock: the last stage of synthesis. Feet that the contact labels say are on
// the floor stay where they are planted; swing feet lift clear of the floor; each leg is solved
// with analytic two-bone IK (hip–knee–ankle) with its knee direction kept.
//
// Per foot (left: hip 1, knee 4, ankle 7, toe 10; right: 2, 5, 8, 11) the stage computes one
// displacement D(f) of the rigid foot (ankle and toe move together; the ankle's world rotation is
// kept) and moves the ankle by it with twoBoneIk:
//   contact run [b, e) (foot_contact.h labels of the input motion): the toe's floor position is
//     fixed at its mean over the run, and the foot's lowest sole vertex ("left_foot_sole" /
//     "right_foot_sole" contact part) is brought onto the floor (neither floating nor through it);
//   swing between two runs: D eases (smoothstep) from its value at the end of one run to its value
//     at the start of the next, so the foot leaves and lands continuously; then the foot is raised
//     until the toe clears the floor by at least clearance(s) = min(maxClearance, clearancePerStep
//     × step length) × sin(π s), s ∈ [0, 1] the swing phase (captured swing feet rise 8–10 cm at
//     mid-swing; the training walks' median toe clearance is 0.10 m; a foot that shuffles in place
//     barely lifts);
//   before the first / after the last run D is that run's boundary value;
//   in every frame the foot comes up at least far enough that its lowest sole vertex is not below
//   the floor.
// The spine, arms and head keep their rotations; the pelvis only comes down where a leg cannot
// otherwise reach its foot (pelvisDrop). Deterministic; elementary functions from
// portable_math.h (same bits natively and in WebAssembly).
#pragma once
#include "longmotion/body_model.h"
#include "longmotion/foot_contact.h"
#include "longmotion/retarget.h"

namespace lm {

/// Analytic two-bone IK in world space. a, b, c: current root (hip), middle (knee) and end
/// (ankle) joint positions; target: where c should go. The middle joint turns about the chain's
/// hinge axis n = (a − b) × (c − b) (fallback when the chain is straight: `hingeFallback`, the
/// axis about which a positive rotation flexes the joint) to give the distance |target − a|,
/// clamped to [|la − lb| + 1e-4, maxReach · (la + lb)]; then the whole chain turns about a by the
/// minimal rotation onto the target direction.
/// Results: rootRot and midRot are world-space rotations to pre-multiply the root's and the
/// middle joint's global rotations with (new R_root = rootRot · R_root, new R_mid = midRot · R_mid);
/// end is the new end position; reached = |end − target| < 1e-4 m (false when clamped).
struct TwoBoneIkResult {
  Mat3 rootRot = Mat3::Identity(), midRot = Mat3::Identity();
  Vec3 end = Vec3::Zero();
  bool reached = false;
};
TwoBoneIkResult twoBoneIk(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& target, const Vec3& hingeFallback,
                          float maxReach = 0.995f);

struct FootLockOptions {
  FootContactOptions contact;    ///< labels of the input motion
  float floorY = 0.f;            ///< floor height (m)
  float maxReach = 0.995f;       ///< IK reach limit as a fraction of thigh + shin length
  bool lift = true;              ///< raise swing feet (clearance profile above)
  float maxClearance = 0.10f;    ///< toe clearance at mid-swing for long steps (m)
  float clearancePerStep = 0.18f;///< clearance per metre of step length (short steps lift less)
  int minSwingFrames = 4;        ///< shorter swings are not lifted
  /// A frame in which neither foot is labelled keeps its lower foot planted when that foot's sole
  /// is within supportHeightM of the floor (walks have no flight phase; jumps still fly).
  bool keepSupport = true;
  /// Lower the pelvis where a displaced ankle is out of the leg's reach (eased over ±3 frames);
  /// false leaves the root as it is and the IK clamps.
  bool pelvisDrop = true;
  float supportHeightM = 0.05f;
};

struct FootLockReport {
  FootContacts labels;          ///< contact labels used (the input motion's, with keepSupport's additions)
  int runs = 0;                 ///< contact runs (both feet)
  int lifted = 0;               ///< swings lifted
  int unreached = 0;            ///< leg solves clamped by the reach limit (frames × legs)
  double maxDisplacementM = 0;  ///< largest |D| applied
  double maxPelvisDropM = 0;    ///< largest pelvis drop (pelvisDrop)
};

/// Runs the stage on `motion` in place (its frames' pose rotations of hips, knees and ankles).
/// Throws lm::Error("foot lock: ...") on an empty motion, non-finite values or bad options.
FootLockReport footLock(const BodyModel& model, Motion& motion, const FootLockOptions& o, BodyWorkspace& ws);

}  // namespace lm
