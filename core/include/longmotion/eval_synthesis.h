// longmotion — long-term synthesis with an exchangeable segment stage, for the evaluation's
// baselines (docs/eval.md). synthesizeWith is LongTermSynthesizer::synthesize
// (synthesizer.h) step for step — the same plan, the same CVAE sub-goal bodies for the same
// seed, the same chaining and optimizer — except that the 2-second segments between the sub-goal
// bodies come from a SegmentMethod. With segmentsOursOf(models) it gives synthesize's motion bit
// for bit (tests/test_eval_synthesis.cpp checks it).
#pragma once
#include <functional>
#include <string>

#include "longmotion/retrieval.h"
#include "longmotion/synthesizer.h"

namespace lm {

/// Linear interpolation (t, p, h lerped, r slerped) of the sub-goal bodies.
SegmentMethod segmentsLinear();
/// RouteNet + PoseNet (either variant; no-scene and t-only ablations are just other weights).
SegmentMethod segmentsRoutePose(const RouteNet& route, const PoseNet& pose, const std::string& name);
/// The same for an ensemble of pairs (the mean of their predictions; predictSegments).
SegmentMethod segmentsRoutePose(std::vector<const RouteNet*> routes, std::vector<const PoseNet*> poses, const std::string& name);
SegmentMethod segmentsBase(const BaseNet& base, const std::string& name);
/// HSNMS-like: memory-bank retrieval + bidirectional blending (retrieval.h). Canonical only.
SegmentMethod segmentsRetrieval(const MotionBank& bank, const std::string& name = "HSNMS-like retrieval");
/// Route+CVAE (paper §4.3, after Zhang et al. 2020): the route (t, r) of every frame from RouteNet;
/// the pose (p, h) of every frame from the `ours` SubgoalCVAE conditioned on the scene crop
/// re-centred on that frame's pelvis floor point and heading. One latent z ~ N(0, I) per segment
/// (from `seed` and the segment's start body), shared by its 60 frames. The CVAE condition is computed
/// at every 6th frame and the last and interpolated linearly in between. Canonical only (ours route).
SegmentMethod segmentsRouteCvae(const RouteNet& route, const SubgoalCVAE& cvae, std::uint64_t seed,
                                const std::string& name = "Route+CVAE");
/// The Route+CVAE prediction for one batch (used by segmentsRouteCvae and the reconstruction table).
nn::Tensor predictRouteCvae(const RouteNet& route, const SubgoalCVAE& cvae, const SegmentBatch& b, nn::Rng& rng);

}  // namespace lm
