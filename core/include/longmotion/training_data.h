// longmotion — the training sets of the learned stages, read from a `longmotion dataset build`
// file (dataset.h), with batching for the networks (networks.h) and the boxes of each sample's
// scene recipe for the in-graph penetration and contact terms (box_sdf.h).
//
// Two coordinate conventions:
//   canonical  segments: the start body's floor point at the origin, heading +Z (as stored);
//              sub-goals: the stored crop frame (body within 0.5 m of the origin, any heading);
//   world      the recipe's world frame = the clip's motion-capture frame, nothing normalized —
//              what the reference implementation fed its networks (the `paper` variant).
#pragma once
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "longmotion/body_model.h"
#include "longmotion/box_sdf.h"
#include "longmotion/dataset.h"
#include "longmotion/nn/tensor.h"

namespace lm {

struct SegmentSample {
  std::vector<BodyVec> frames;   ///< 62 canonical body vectors (start, 60 in-between, end)
  Eigen::Matrix<float, kBetas, 1> beta;
  CanonicalFrame frame;          ///< canonical frame in the recipe's world
  int clip = 0, mirrored = 0, startFrame = 0;
  SegmentClass cls = SegmentClass::Walk;
  Split split = Split::Train;
  std::vector<int> recipes;      ///< per pairing k
  std::vector<int> pointOffset;  ///< per pairing: first float of its P×3 points in TrainingData::points
};

struct SubgoalSample {
  BodyVec body;                  ///< in the crop frame
  Eigen::Matrix<float, kBetas, 1> beta;
  CanonicalFrame frame;          ///< crop frame in the recipe's world
  int clip = 0, mirrored = 0, frameIndex = 0;
  BodyState state = BodyState::Standing;
  Split split = Split::Train;
  std::vector<int> recipes;
  std::vector<int> pointOffset;
};

struct TrainingData {
  std::string source;
  int pairings = 0;              ///< K
  int points = 0;                ///< P per crop
  std::vector<SegmentSample> segments;
  std::vector<SubgoalSample> subgoals;
  std::vector<float> segmentPoints, subgoalPoints;  ///< crops, canonical frames
  std::vector<std::vector<OrientedBox>> recipeBoxes;  ///< per recipe, world frame
  std::vector<std::string> clipNames;
  std::map<std::string, std::string> metadata;

  std::vector<int> segmentIndices(Split s) const;
  std::vector<int> subgoalIndices(Split s) const;
};

/// Reads a dataset file. Throws lm::Error naming the file when it is not a longmotion dataset
/// ("format" metadata), a tensor is missing or has an unexpected shape, or values are not finite.
TrainingData loadTrainingData(const std::string& path);

/// Rest pelvis J0(β) of the model (the canonical maps need it).
Vec3 restPelvis(const BodyModel& model, const Eigen::Matrix<float, kBetas, 1>& beta, BodyWorkspace& ws);

/// Body vector (t, r part) moved by a canonical frame into its world (p, h unchanged).
BodyVec bodyVecToWorld(const BodyVec& b, const CanonicalFrame& f, const Vec3& restPelvis);
BodyVec bodyVecToCanonical(const BodyVec& b, const CanonicalFrame& f, const Vec3& restPelvis);

/// Linear interpolation of the 60 in-between frames of a segment (the baseline and the input of
/// the temporal networks): t and p, h lerped, r slerped (6D → rotation → quaternion slerp → 6D).
/// out[k] for k = 1..60 at s = k / 61.
void interpolateSegment(const BodyVec& start, const BodyVec& end, std::vector<BodyVec>& out);

/// A batch of segments for the networks. Shapes: start/end [B, 65], target [B, 60, 65],
/// interp [B, 60, 65] (interpolateSegment of start/end), points [B, P', 3], beta [B, 10].
/// world = true maps bodies and points into the recipe world (paper variant).
struct SegmentBatch {
  nn::Tensor start, end, target, interp, points, beta;
  nn::Tensor probes;  ///< [B, 60, kSceneProbes] sceneProbeFeatures of each row (the `ours` networks' per-frame scene input)
  std::vector<int> index, pairing;
  std::vector<std::vector<OrientedBox>> boxes;  ///< per sample: its pairing's recipe boxes (batch frame), for scene metrics
  int size() const { return int(index.size()); }
};
/// Scene probes: the scene's signed distance at kSceneProbes points around each in-between frame's
/// interpolated pelvis, laid out in that frame's heading — lateral −0.25 / 0 / 0.25 m × forward
/// −0.25 / 0 / 0.25 / 0.5 m × height −0.8 / −0.45 / −0.15 / +0.2 m from the pelvis — clamped to
/// [−0.2, 0.5] m and divided by 0.25. A PointNet's one global crop feature says little the start
/// and end bodies do not (eval recon: swapping two segments' crops moved MPJPE by 0.2 mm); the
/// probes say, frame by frame, where the seat, the table edge and the floor are around the body.
/// (Probes that ignore the floor — furniture only — were worse: 2 members 136.2 mm against 132.3.)
constexpr int kSceneProbes = 48;
/// interp: the 60 in-between frames × 65 (the batch's frame); restPelvis: J0(β); sdf: signed
/// distance of a point given in that frame (negative inside). Writes 60 × kSceneProbes floats.
void sceneProbeFeatures(const float* interp, const Vec3& restPelvis, const std::function<float(const Vec3&)>& sdf, float* out);
/// The probe point q (0 ≤ q < kSceneProbes) of a pelvis position and heading (radians).
Vec3 sceneProbePoint(const Vec3& pelvis, float headingRad, int q);

struct BatchOptions {
  int points = 512;     ///< crop points used (≤ stored P): a random subset when rng is given, else every (P / points)-th
  bool world = false;
};
/// Fills batch from the samples idx[0..n) with pairing k per sample (pairing[i] < 0: drawn from
/// rng); probes from the pairing's recipe boxes and the floor (y = 0). rng null → deterministic choice (pairing 0, strided points). `pelvis` supplies J0(β) per
/// sample (needed when world = true).
void makeSegmentBatch(const TrainingData& d, const std::vector<int>& idx, const BodyModel& model,
                      const BatchOptions& o, nn::Rng* rng, SegmentBatch& batch);

/// Rows of the `ours` CVAE condition (SubgoalBatch::cond): (x, z) of the pelvis floor point and
/// (sin h, cos h) of the heading in the crop frame, then the intended body state one-hot
/// (standing, seated, floor, lying). The state is what the request asks for at that sub-goal (the
/// end of a sit is seated): with seated sub-goals ~4 % of the data, a CVAE that had to infer it
/// from the scene points alone never sat (0 of 50 held-out seated sub-goals).
constexpr int kCvaeCondDim = 8;
void cvaeCondition(float* out, float x, float z, float headingRad, BodyState state);

/// A batch of sub-goals: body [B, 65], beta [B, 10], points [B, P', 3], cond [B, 8] (cvaeCondition
/// with the sample's own state), state per sample, boxes per sample (crop
/// frame; or world when o.world).
struct SubgoalBatch {
  nn::Tensor body, beta, points, cond;
  std::vector<BodyState> state;
  std::vector<std::vector<OrientedBox>> boxes;
  std::vector<int> index;
  int size() const { return int(index.size()); }
};
void makeSubgoalBatch(const TrainingData& d, const std::vector<int>& idx, const BodyModel& model,
                      const BatchOptions& o, nn::Rng* rng, SubgoalBatch& batch);

}  // namespace lm
