// longmotion — losses, data-parallel training steps and the reconstruction evaluation of the
// learned stages (networks.h). The CLI (`longmotion train`, cli/cmd_train_nets.cpp)
// drives these; tests run them on tiny sets.
#pragma once
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "longmotion/body_ops.h"
#include "longmotion/networks.h"
#include "longmotion/nn/optim.h"
#include "longmotion/pose_prior.h"

namespace lm {

// ------------------------------------------------------------------ losses (means over the batch)

/// Optional joint term of the segment losses (`train --joint-loss W`): W × the mean distance (m)
/// of the 22 body joints of the predicted in-between bodies to the targets' — the parameter L1
/// weighs a root-rotation error like any other channel, though it moves every joint. ctx: a
/// context with joints (segmentJointContext); one per thread.
struct SegmentJointTerm {
  const PosePrior* prior = nullptr;
  std::shared_ptr<BodyOpContext> ctx;
  float weight = 0;
};
/// Context for the joint term: the 55 joints (plus vertex 0: the op needs a non-empty subset).
std::shared_ptr<BodyOpContext> segmentJointContext(const BodyModel& model);
/// Mean joint distance (m, 22 body joints) of bodies [B, 60, 65] (any frame, with b.beta) to b.target.
nn::Var segmentJointError(nn::Tape& t, nn::Var bodies, const SegmentBatch& b, const PosePrior& prior,
                          const std::shared_ptr<BodyOpContext>& ctx);

/// L1 of the predicted route against target (t, r) of the 60 in-between frames (+ the joint
/// term of (predicted route, target pose) when jt has a weight).
nn::Var routeLoss(nn::Tape& t, const RouteNet& net, const SegmentBatch& b, const SegmentJointTerm* jt = nullptr);
/// L1 of the predicted (p, h) given a route [B, 60, 9] (a constant: RouteNet is frozen) (+ the
/// joint term of (route, predicted pose)).
nn::Var poseLoss(nn::Tape& t, const PoseNet& net, const SegmentBatch& b, const nn::Tensor& route,
                 const SegmentJointTerm* jt = nullptr);
/// L1 of all 65 channels.
nn::Var baseLoss(nn::Tape& t, const BaseNet& net, const SegmentBatch& b);

struct CvaeLossWeights {
  float kl = 0.1f;            ///< annealed by the caller
  float rec = 0.1f;           ///< on (L1 p + 0.5 L1 t + L1 r + 0.1 L1 h), each L1 summed over its block
  float penetration = 0.01f;  ///< Σ over body vertices of max(0, −SDF) (m), per body
  /// mean over the active contact vertices of ρ(max(0, SDF)), ρ(d) = d² / (d² + 0.05²). The
  /// reference sums over vertices with weight 0.01; a mean keeps the term in [0, 1] whatever the
  /// vertex count, so its weight is 0.1 here.
  float contact = 0.1f;
};
struct CvaeLossParts {
  nn::Var total, kl, rec, penetration, contact;
};
/// Contact vertices: foot soles always, gluteus and thighs when the sample is seated.
/// `body` poses the decoded bodies (its vertex subset is used for penetration; contact uses the
/// feet / gluteus entries of the subset, see cvaeVertexSubset).
CvaeLossParts cvaeLoss(nn::Tape& t, const SubgoalCVAE& net, const SubgoalBatch& b, const PosePrior& prior,
                       const std::shared_ptr<BodyOpContext>& body, const CvaeLossWeights& w, nn::Rng& rng);
/// Vertex subset for the CVAE's in-graph body: every `stride`-th vertex plus every contact
/// vertex of the soles, gluteus and thighs (the contact terms need them).
std::vector<int> cvaeVertexSubset(const BodyModel& model, int stride = 8);

/// Decodes a 65-d body vector batch [B, 65] into posed points with the prior (tape graph).
BodyOutput poseBodyVectors(nn::Tape& t, nn::Var body, const PosePrior& prior, const std::shared_ptr<BodyOpContext>& ctx,
                           nn::Var beta);

// ------------------------------------------------------------------ inference

/// Route + pose of a batch with frozen networks: → [B, 60, 65] (r kept raw 6D).
nn::Tensor predictSegments(const RouteNet& route, const PoseNet& pose, const SegmentBatch& b);
/// An ensemble: the mean of predictSegments over the pairs (route[k], pose[k]) — t, 6D r (a mean
/// of nearby rotations; every consumer orthonormalizes 6D), latent p and h averaged. Throws
/// lm::Error for no pairs or mismatching counts.
nn::Tensor predictSegments(const std::vector<const RouteNet*>& routes, const std::vector<const PoseNet*>& poses,
                           const SegmentBatch& b);
nn::Tensor predictSegmentsBase(const BaseNet& base, const SegmentBatch& b);
/// Linear interpolation baseline: b.interp.
/// Sub-goal bodies: z ~ N(0, I) from rng (or z = 0 when rng is null) → [B, 65].
nn::Tensor sampleSubgoals(const SubgoalCVAE& net, const SubgoalBatch& b, nn::Rng* rng);
/// K samples per row of b with the condition (PointNet and all) computed once per row:
/// → [B·K, 65], row i·K + k is sample k of row i. z drawn from rng in that order.
nn::Tensor sampleSubgoalsTiled(const SubgoalCVAE& net, const SubgoalBatch& b, int K, nn::Rng& rng);

// ------------------------------------------------------------------ reconstruction metrics (docs/eval.md)

struct ReconMetrics {
  int segments = 0;
  double l1t = 0, l1r = 0, l1p = 0;  ///< mean L1 × 100 over the 60 in-between frames
  double mpjpeMm = 0, mpvpeMm = 0;   ///< mean per-joint (22 body joints) / per-vertex error, mm
  double v2vMm = 0;                  ///< neighbour v2v: mean error of the per-frame vertex displacement, mm
  /// In the paired scene (b.boxes and the floor y = 0; the in-scene view of the same
  /// frames): vertices with SDF < 0 (%, mean over frames) and the deepest vertex per frame (mm,
  /// mean over frames).
  double insidePct = 0, deepestMm = 0;
};
/// Compares predictions [B, 60, 65] with b.target (both decoded with the prior, posed with β of
/// each sample; frames of the batch's frame). Accumulates into m (call finishRecon at the end).
/// The scene terms use every vertexStride-th vertex of the prediction against b.boxes (left 0 when
/// the batch has no boxes).
void accumulateRecon(const BodyModel& model, const PosePrior& prior, const SegmentBatch& b, const nn::Tensor& pred,
                     ReconMetrics& m, int vertexStride = 4);
void finishRecon(ReconMetrics& m);

// ------------------------------------------------------------------ data-parallel steps

/// Runs `fn(replica r, first, count)` for the batch split over `threads` contiguous parts (each
/// on its own thread and replica), then sums every replica's gradients into replica 0 weighted
/// by its share of the batch. Replicas must be built alike (same parameter names and shapes);
/// before the call their values are copied from replica 0. fn returns the part's mean loss; the
/// batch-weighted mean is returned.
double parallelStep(const std::vector<nn::ParamStore*>& replicas, int batch,
                    const std::function<double(int replica, int first, int count)>& fn);

}  // namespace lm
