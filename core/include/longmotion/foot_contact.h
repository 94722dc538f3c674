// longmotion — foot contact labels: which of the four foot points (left heel, left toe, right
// heel, right toe) rest on the floor in each frame of a motion.
//
// The heel point is the ankle joint (7 left, 8 right) and the toe point the toe-base joint
// (10 left, 11 right) of the SMPL-X layout. A point is in contact in frame f when it is both
//   low:  its height above the floor minus its height in the rest pose standing on the floor
//         (FootRest) is below heightM, and
//   still: its horizontal speed (central difference over frames f−1, f+1; one-sided at the
//         ends) is below speedMps.
// Then each point's labels are cleaned: gaps of ≤ maxGapFrames non-contact frames between two
// contact runs are filled, and contact runs shorter than minRunFrames are dropped.
// The default thresholds come from the retargeted CMU walks (docs/decisions.md): stance heels and
// toes stay within 1–3 cm of their rest height and move at 0.05–0.3 m/s (retargeting jitter),
// swing feet move at 1–4 m/s and rise 8–15 cm.
#pragma once
#include <array>
#include <cstdint>
#include <vector>

#include "longmotion/body_model.h"
#include "longmotion/common.h"

namespace lm {

/// The four foot points, in label order.
enum FootPoint : int { kLeftHeel = 0, kLeftToe = 1, kRightHeel = 2, kRightToe = 3 };
constexpr int kFootPoints = 4;
/// Joint index of each foot point (ankle, toe base).
constexpr std::array<int, kFootPoints> kFootPointJoint = {7, 10, 8, 11};

/// Heights of the foot points above the lowest sole vertex in the rest pose (identity rotations)
/// at β: heel (ankle joint) and toe (toe-base joint), metres.
struct FootRest {
  float heel = 0.f, toe = 0.f;
};
FootRest footRest(const BodyModel& model, const Eigen::Matrix<float, kBetas, 1>& beta, BodyWorkspace& ws);

struct FootContactOptions {
  float heightM = 0.035f;  ///< contact when height − rest height < this
  float speedMps = 0.40f;  ///< and horizontal speed < this
  int maxGapFrames = 2;    ///< fill non-contact gaps this short between contact runs
  int minRunFrames = 3;    ///< drop contact runs shorter than this
};

/// Per-frame labels, bit k = FootPoint k in contact.
struct FootContacts {
  std::vector<std::uint8_t> bits;
  int numFrames() const { return int(bits.size()); }
  bool at(int frame, int point) const { return (bits.at(size_t(frame)) >> point) & 1u; }
  /// Left foot (k = 0) or right foot (k = 1) in contact: its heel or its toe.
  bool foot(int frame, int k) const { return at(frame, 2 * k) || at(frame, 2 * k + 1); }
};

/// Labels from joint positions: joints[f] is the 55×3 (or ≥ 12 rows) joint array of frame f,
/// world frame, +Y up. fps > 0. Throws lm::Error("foot contacts: ...") on empty input, too few
/// rows, non-finite values or bad options.
FootContacts footContactLabels(const std::vector<Points>& joints, float fps, float floorY, const FootRest& rest,
                               const FootContactOptions& o = {});

/// A run of consecutive frames [begin, end) in which foot k (0 left, 1 right) is in contact.
struct ContactRun {
  int foot = 0, begin = 0, end = 0;
};
/// Every contact run of both feet, ordered by foot then begin.
std::vector<ContactRun> contactRuns(const FootContacts& c);

}  // namespace lm
