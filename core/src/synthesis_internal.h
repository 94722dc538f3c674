// Pieces shared by synthesizer.cpp (one start → end request) and synthesis_steps.cpp (scripts).
#pragma once
#include <vector>

#include "longmotion/motion_matching.h"
#include "longmotion/synthesizer.h"

namespace lm::detail {

/// A captured transition of `kind` placed on a seat: at the seat's seated point facing its
/// heading, starting from the pelvis height `height` (m above the floor) and raised or lowered
/// (two passes) until the seated frame's gluteus rests on the seat top. `height` receives the
/// final seated pelvis height.
std::vector<BodyVec> placeOnSeat(const MotionDatabase& db, TransitionKind kind, const BodyModel& body, const PosePrior& prior,
                                 const Eigen::Matrix<float, kBetas, 1>& beta, const SitTarget& seat, const FloorXZ& at,
                                 float& height, float floorY, const Vec3& rest, BodyWorkspace& ws);

/// The stance foot of a posed frame (ws after bodyForward): the lower ankle, both when both are
/// within 4 cm of the lower one (kContactLeftFoot / kContactRightFoot bits).
std::uint32_t stanceFeet(const BodyWorkspace& ws);

/// A request point a little off the walkable area (a click beside a table leg) moved onto it: the
/// nearest walkable point when it is within `snap` m (the move recorded in res.snapped under
/// `name`), else p unchanged (the planner then refuses it, naming the nearest walkable point).
FloorXZ snapToWalkable(const WalkableMap& walk, const FloorXZ& p, float snap, const std::string& name, SynthesisResult& res);

/// Whether the posed body (every 4th vertex) is more than 1 cm inside the scene anywhere.
bool penetrates(const BodyParams& frame, const BodyModel& body, const SceneSDF& sdf, BodyWorkspace& ws);

/// Runs the MotionOptimizer on frames [a, b] of mf (anchors inside the range held, contact parts
/// per frame) with the request's settings; returns its result for the range.
MotionOptimizerResult optimizeRange(std::vector<MotionFrame>& mf, int a, int b, const std::vector<int>& anchors,
                                    const std::vector<std::uint32_t>& contactParts, const BodyModel& body,
                                    const PosePrior& prior, const PreparedScene& ps, const SynthesisRequest& rq,
                                    const std::function<void(double)>& progress);

/// The result's motion: mf decoded at 30 fps with the request's β, then the foot lock (when the
/// request optimizes and locks feet; res.footLock, res.seconds.footLock), and the sub-goal bodies
/// at res.subgoalFrames.
void finishMotion(const std::vector<MotionFrame>& mf, const BodyModel& body, const PosePrior& prior, const SynthesisRequest& rq,
                  float floorY, BodyWorkspace& ws, SynthesisResult& res);

}  // namespace lm::detail

namespace lm {
/// synthesize() for a request with steps (synthesis_steps.cpp).
SynthesisResult synthesizeSteps(const SynthesisModels& models, const PreparedScene& ps, const BodyModel& body,
                                const SynthesisRequest& rq, const SynthesisProgress& progress);
}  // namespace lm
