// longmotion — LongTermSynthesizer: the whole method end to end.
//
//   request → scene preparation (SDF, contact KD-tree, walkable map) → planned route and
//   sub-goals (planner.h; beyond the paper, which needed every sub-goal typed in) → CVAE bodies
//   at the sub-goals (best of K samples by collision and contact) → 2-second segments between
//   consecutive bodies (RouteNet + PoseNet, batched) → one chained sequence → MotionOptimizer
//   (two stages, sub-goal bodies anchored) → a Motion at 30 fps.
//
// Everything runs on the calling thread with explicit seeds: same scene, request, models and
// build → same bits. Nothing is global: models and prepared scenes are values the caller owns
// and may reuse across requests (the web page keeps one of each).
#pragma once
#include <array>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "longmotion/foot_lock.h"
#include "longmotion/gait_metrics.h"
#include "longmotion/motion_matching.h"
#include "longmotion/motion_optimizer.h"
#include "longmotion/networks.h"
#include "longmotion/planner.h"
#include "longmotion/pose_prior.h"
#include "longmotion/retarget.h"
#include "longmotion/scene.h"
#include "longmotion/walkable_map.h"

namespace lm {

/// Scene + everything derived from it that synthesis queries.
struct PreparedScene {
  Scene scene;
  SceneSDF sdf;
  ContactIndex contacts;
  WalkableMap walk;
  double sdfSeconds = 0, contactSeconds = 0, walkSeconds = 0;
};
struct PrepareOptions {
  float voxel = 0.02f;        ///< SDF voxel (m)
  float contactSpacing = 0.02f;
  float bodyRadius = 0.2f;    ///< walkable-map clearance
  int threads = 2;
};
/// Builds the SDF, the contact index and the walkable map. Throws lm::Error naming the scene when
/// it is empty or too large for the SDF budget.
PreparedScene prepareScene(Scene scene, const PrepareOptions& o = {});

/// The learned stages and the pose prior, loaded once.
struct SynthesisModels {
  std::unique_ptr<PosePrior> prior;
  /// RouteNet + PoseNet pairs (ensemble members; PoseNet k was trained on RouteNet k): the
  /// segments are the mean of the pairs' predictions (predictSegments). One pair for a plain file.
  std::vector<std::unique_ptr<RouteNet>> routes;
  std::vector<std::unique_ptr<PoseNet>> poses;
  std::unique_ptr<SubgoalCVAE> cvae;
  /// Captured walking for Locomotion::Matching (motion_matching.h); null: only networks.
  std::unique_ptr<MotionDatabase> motion;
  std::string source;
  std::vector<const RouteNet*> routeMembers() const;
  std::vector<const PoseNet*> poseMembers() const;
  /// Loads pose_prior, route_<v>, pose_<v>, cvae_<v> and motion_db .safetensors from dir (v = ours
  /// or paper).
  static SynthesisModels load(const std::string& dir, NetVariant v = NetVariant::Ours);
  /// Same from file bytes (WebAssembly: fetched by the page); `motion` empty = no database.
  /// Errors name `source`.
  static SynthesisModels fromBytes(const std::string& prior, const std::string& route, const std::string& pose,
                                   const std::string& cvae, const std::string& source, const std::string& motion = {});
};

enum class EndAction { Walk, Sit, Lie };
/// How the walking part of a route is made: Matching = captured walking along the whole route
/// (MotionMatcher, motion_matching.h; the networks make only a sit's last segment); Networks =
/// the paper's sub-goal bodies every 2 s and RouteNet + PoseNet (or the given segment method)
/// between them.
enum class Locomotion { Matching, Networks };
const char* locomotionName(Locomotion l);
/// "matching" / "networks"; throws lm::Error naming `what` otherwise.
Locomotion parseLocomotion(const std::string& s, const std::string& what);
const char* endActionName(EndAction a);
/// "walk" / "sit" / "lie"; throws lm::Error naming `what` otherwise.
EndAction parseEndAction(const std::string& s, const std::string& what);

/// The optimizer settings synthesis uses by default (see SynthesisRequest::optimizer).
MotionOptimizerOptions synthesisOptimizerDefaults();

/// One step of a script (SynthesisRequest::steps); each starts where the previous one ended.
///   walk  walk to `at`;
///   sit   walk to the seat nearest `at` (within 1.5 m), sit down, stay seated `seconds`, and stand
///         up when a later step follows;
///   lie   lie on the bed nearest `at` (not supported by the committed motion database: refused).
struct SynthesisStep {
  EndAction kind = EndAction::Walk;
  Eigen::Vector2f at = Eigen::Vector2f::Zero();
  float seconds = 3.f;  ///< sit / lie: time held, [0, 60]
};
/// The CLI / page grammar: steps separated by ';', each "walk@x,z", "sit@x,z[:seconds]" or
/// "lie@x,z[:seconds]" (spaces allowed). Throws lm::Error "<what>: step N ...: <reason>" for an
/// unknown kind, a malformed or non-finite point, seconds outside [0, 60], an empty list or more
/// than 32 steps.
std::vector<SynthesisStep> parseSteps(const std::string& text, const std::string& what);

struct SynthesisRequest {
  Eigen::Vector2f start = Eigen::Vector2f::Zero();   ///< floor (x, z)
  std::optional<float> startHeadingDeg;              ///< none: along the route
  Eigen::Vector2f end = Eigen::Vector2f::Zero();     ///< floor (x, z); for sit: near the seat to use
  std::optional<float> endHeadingDeg;                ///< walk only; none: along the arrival
  std::vector<Eigen::Vector2f> via;                  ///< optional points the route passes through
  EndAction action = EndAction::Walk;
  /// A script instead of end / action (at most 32 steps; needs Locomotion::Matching).
  std::vector<SynthesisStep> steps;
  Eigen::Matrix<float, kBetas, 1> beta = Eigen::Matrix<float, kBetas, 1>::Zero();
  std::uint64_t seed = 1;
  int candidates = 6;             ///< CVAE samples per sub-goal; the best by collision + contact is kept
  bool optimize = true;           ///< run the MotionOptimizer
  /// After the MotionOptimizer (only when optimize is on): the foot-lock stage (foot_lock.h) —
  /// planted feet fixed on the floor, swing feet lifted, legs solved with two-bone IK.
  bool footLock = true;
  bool useNetworks = true;        ///< false: linear interpolation between the sub-goal bodies (baseline)
  Locomotion locomotion = Locomotion::Matching;
  LocomotionOptions walking;      ///< the MotionMatcher's settings (headings come from the request)
  /// Default: two stages at lr 0.01 with a 10× heavier smoothness term and E_foot 3 (stage 1:
  /// 20 it, contact 1, collision 2, smooth 5; stage 2: 50 it, 0.5, 1, 5, foot 3; E_col per 100 vertices, see
  /// motion_optimizer.h; collision 20/10 gave non-collision 0.998 but contact 0.908 over the 20
  /// runs of scripts/eval_synthesis.mjs, 2/1 gives 0.995 and 0.994). The reference's
  /// weights (MotionOptimizerOptions' defaults: lr 0.02, smooth 0.5) leave Adam's per-step noise in
  /// the motion: on the demo walk they give jerk 1130 m/s³ and foot skating 0.96 m/s, these 311 and
  /// 0.72 (captured walks: 140–310 and 0.2–0.3).
  MotionOptimizerOptions optimizer = synthesisOptimizerDefaults();
  SubgoalOptions spacing;         ///< sub-goal spacing along the route
  int maxSegments = 60;           ///< refuse longer requests (each segment is 2 s)
  /// Start, via points and a walk's end that lie off the walkable area by at most this much (m)
  /// move to the nearest walkable point (SynthesisResult::snapped says which and how far); 0 =
  /// strict (such points are refused). Within [0, 2].
  float snap = 0.3f;
};

/// Checks ranges and finiteness; throws lm::Error "request: <field> <reason>".
void validateRequest(const SynthesisRequest& r);

struct StageTimes {
  double plan = 0, subgoals = 0, walking = 0, segments = 0, optimize = 0, footLock = 0, total = 0;
};

struct SynthesisResult {
  Motion motion;                        ///< 30 fps, β of the request
  std::vector<int> subgoalFrames;       ///< frame index of every sub-goal body
  std::vector<BodyParams> subgoalBodies;
  PlannedPath path;                     ///< planned floor route (start → end, via points)
  std::vector<std::uint32_t> contactParts;  ///< per frame, as given to the optimizer
  MotionEnergies before, after;         ///< optimizer energies (zero when not optimized)
  std::vector<MotionEnergies> history;
  MotionOptimizerProfile optimizerProfile;  ///< where the optimizer's time went
  std::optional<FootLockReport> footLock;   ///< the foot-lock stage's labels and counts (when it ran)
  std::optional<SitTarget> sit;         ///< the seat used (sit)
  /// The MotionMatcher's counts (Locomotion::Matching): database searches, switches to another
  /// frame, walking frames, and how far its last frames were moved to end at the route's end.
  struct Walking {
    int searches = 0, switches = 0, frames = 0;
    float endCorrectionM = 0;
  };
  std::optional<Walking> walking;
  /// Per script step: its frames [first, last], the target, and for a sit the seated frame scored
  /// by sitCheck (the last frame before standing up) and the seat used.
  struct Step {
    EndAction kind = EndAction::Walk;
    int first = 0, last = 0, seatedFrame = -1;
    Eigen::Vector2f target = Eigen::Vector2f::Zero();
    std::optional<SitTarget> seat;
  };
  std::vector<Step> steps;
  /// Request points moved onto the walkable area (SynthesisRequest::snap): "start", "via 1", …, "end".
  struct Snapped {
    std::string point;
    Eigen::Vector2f from = Eigen::Vector2f::Zero(), to = Eigen::Vector2f::Zero();
    float movedM = 0;
  };
  std::vector<Snapped> snapped;
  StageTimes seconds;
};

/// progress(stage name, fraction 0..1 of the whole request).
using SynthesisProgress = std::function<void(const std::string& stage, double fraction)>;

/// Runs the request. Errors (lm::Error, one line): invalid request; start / end / via not
/// walkable or not reachable (planner's message); sit without a seat near `end`; lie with
/// weights that have no lying data; a route needing more than maxSegments segments.
SynthesisResult synthesize(const SynthesisModels& models, const PreparedScene& scene, const BodyModel& body,
                           const SynthesisRequest& request, const SynthesisProgress& progress = {});

/// A segment stage: the batch of the sub-goal pairs (start, end, interp, crop points, β; in the
/// canonical segment frame, or in the world when `world`) → [S, 60, 65] in-between bodies in the
/// same frame. `points` = crop points per segment put in the batch.
struct SegmentMethod {
  std::string name;
  bool world = false;
  int points = 512;
  std::function<nn::Tensor(const SegmentBatch&)> predict;
};

/// synthesize(models, scene, body, request) with the segment stage replaced by `method`
/// (request.useNetworks is ignored). models needs prior and cvae (route / pose are not used).
SynthesisResult synthesizeWith(const SynthesisModels& models, const PreparedScene& scene, const BodyModel& body,
                               const SynthesisRequest& request, const SegmentMethod& method,
                               const SynthesisProgress& progress = {});

/// Nearest seat affordance to a floor point (within maxDistance m of its centre on the floor);
/// nullptr when none.
const Affordance* nearestSeat(const Scene& scene, const Eigen::Vector2f& p, float maxDistance = 1.5f);

}  // namespace lm

namespace lm {

/// The in-scene scores of a synthesized motion (definitions in docs/metrics.md).
struct SynthesisScores {
  double nonCollision = 0, contact = 0, penetrationMean = 0, penetrationMax = 0;
  double footSkateMps = 0, jerk = 0, goalErrM = 0;
  bool sitSuccess = false;  ///< only meaningful when the request sat
  double sitGluteusSdf = 0;
  GaitMetrics realism;      ///< the realism ruler (gait_metrics.h) on the joints, floor = the scene's floor
  /// Per script step: walk = its last frame within 0.1 m of its target; sit = sitCheck of its
  /// seated frame; goalErrM / sitGluteusSdf as above.
  struct Step {
    bool success = false;
    double goalErrM = 0, sitGluteusSdf = 0;
  };
  std::vector<Step> steps;
};
/// Poses every frame and scores it against the prepared scene; the goal is the request's end
/// (the seated point for sit).
SynthesisScores scoreSynthesis(const BodyModel& body, const PreparedScene& scene, const SynthesisRequest& request,
                               const SynthesisResult& result);

}  // namespace lm

#include "longmotion/png_write.h"
namespace lm {
/// The summary object of `longmotion synthesize --json` and the JS API's `metrics` (same keys,
/// values rounded to 4 decimals): scene, action, frames, seconds, segments, route_length_m, the
/// scores, sit_success / sit_gluteus_sdf_m (sit), energy_before / energy_after (optimized) and
/// timings_s (plan, subgoals, segments, optimize, synthesize), realism (gaitMetricsJson: the ruler's
/// snake_case keys, undefined metrics null). Callers add their own keys.
std::string synthesisSummaryJson(const std::string& sceneName, const SynthesisRequest& request,
                                 const SynthesisResult& result, const SynthesisScores& scores);

/// Top view of the scene (scene_topview.h) with the planned route (blue), the pelvis trajectory
/// (red), sub-goal positions (black dots) and the start (green) / end (magenta).
RgbImage renderSynthesisTopView(const PreparedScene& scene, const SynthesisResult& result, float pxPerMetre = 60.0f);
}  // namespace lm
