// longmotion — training datasets from motion capture with fitted scenes.
// Three algorithms, one source file each:
//   dataset_motion.cpp   per-frame body state (standing / seated / floor / lying), segment windows
//                        and their classes, canonicalization to a segment start;
//   dataset_pairing.cpp  seeded scene recipes that fit a clip (floor + walls, seats under the
//                        seated pelvis, platforms under raised feet, distractors outside the swept
//                        volume), recipe → Scene, and the fit metrics measured with the scene's SDF;
//   dataset_build.cpp    the whole build: clips → mirrored motions → samples → crops → one
//                        safetensors file (tensors + JSON recipes in "__metadata__") and stats.
//
// Body vector: 65 = t 3 + 6D r 6 + p 32 (PosePrior μ of the 21 body joints) + h 24.
// β (10) is per clip and stored per sample.
#pragma once
#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>
#include "longmotion/body_model.h"
#include "longmotion/mocap_corpus.h"
#include "longmotion/pose_prior.h"
#include "longmotion/retarget.h"
#include "longmotion/scene.h"

namespace lm {

constexpr int kBodyVec = 65;
constexpr int kSegmentFrames = 62;  ///< start + 60 in-between + end
using BodyVec = Eigen::Matrix<float, kBodyVec, 1>;

// ------------------------------------------------------------------ motion analysis

/// Per-frame body state from the motion itself.
enum class BodyState { Standing, Seated, Floor, Lying };
const char* bodyStateName(BodyState s);

/// Segment classes. Locomotion classes come from the manifest category (refined by the motion:
/// a walk window turning > 45° is a turn); the transition classes are detected from the motion.
enum class SegmentClass { Walk, Turn, Jump, Other, SitDown, StandUp, LieDown, GetUp };
constexpr int kSegmentClasses = 8;
const char* segmentClassName(SegmentClass c);

/// Per-frame quantities of a motion posed on a body model (world frame).
struct MotionTrack {
  std::vector<Vec3> pelvis;            ///< joint 0
  std::vector<float> headingDeg;       ///< of the global orientation (headingOf, rotations.h)
  std::vector<float> gluteusMinY;      ///< lowest gluteus vertex
  std::vector<float> leftSoleY, rightSoleY;  ///< lowest sole vertex per foot
  std::vector<float> trunkTiltDeg;     ///< angle of pelvis → neck from vertical
  std::vector<float> thighTiltDeg;     ///< mean angle of hip → knee from horizontal (0 = level)
  std::vector<float> kneeMinY;         ///< lower knee joint height
  std::vector<BodyState> state;        ///< after smoothing (runs shorter than 0.3 s absorbed)
  float standingPelvisY = 0;           ///< 90th percentile of pelvis height
};

/// Poses every frame (vertices included) and derives the per-frame state:
///   Lying   pelvis < 0.35 m and trunk tilted > 60°;
///   Floor   pelvis < 0.45 · standing height and a knee joint or the gluteus < 0.15 m (kneeling,
///           sitting on the ground), not lying;
///   Seated  pelvis < 0.82 · standing height, thighs within 45° of level, gluteus > 0.2 m above
///           the floor, pelvis speed < 0.2 m/s (resting: a body still settling down or already
///           rising is not seated yet);
///   Standing otherwise. Throws lm::Error naming `what` for an empty motion.
MotionTrack analyzeMotion(const BodyModel& model, const Motion& motion, const std::string& what);

/// Floor clean-up of a retargeted clip, before analysis and pairing (the pairing puts a rigid
/// floor at y = 0 under every clip). Two steps:
///  1. toes: skeletons without a toe joint (the Daz convention) or with stiff toes carry the
///     foot rigid through toe-off, so our toes pitch 3–5 cm into the floor while the heel rises.
///     At each frame and foot whose toe vertices (toe-joint weight ≥ 0.5) lie below y = 0, the
///     toe joint is bent up about its own lateral axis just enough that they touch the floor
///     (at most 60°), as a foot bends at the ball;
///  2. lift: where any vertex is still more than 5 mm under the floor (clip starts where the
///     retargeting's contact interpolation has no earlier contact, kneeling and floor clips),
///     the body is raised by the excess, max-filtered (±3 frames) and Gaussian-smoothed
///     (σ = 2 frames) so it fades in and out, never below a frame's own excess.
/// Frames farther than the lift's fade (7 frames) from any frame that needs either are left
/// bit-identical. Deterministic.
struct FloorCleanup {
  int toeFrames = 0;     ///< frames with a toe bent
  int liftedFrames = 0;  ///< frames raised
  double maxLiftM = 0;   ///< largest raise (m)
};
FloorCleanup cleanFloorContact(const BodyModel& model, Motion& motion);

struct SegmentWindow {
  int start = 0;                 ///< first frame; the window is [start, start + 61]
  SegmentClass cls = SegmentClass::Walk;
  float distance = 0;            ///< start–end pelvis distance on the floor (m)
};

/// Windows every `stride` frames. A window whose start and end states differ is a transition
/// (Standing → Seated: SitDown, Seated → Standing: StandUp, any → Lying: LieDown, Lying/Floor →
/// Standing: GetUp) and is kept whatever its distance; other windows are kept if the start–end
/// pelvis distance is ≥ minDistance, labelled by `category` (walk, turn, jump; sit / get_up /
/// other clips' locomotion windows become walk or turn by heading change; anything else Other),
/// with walk → turn when the heading changes by more than 45°, and walk / turn → Other when the
/// pelvis drops below 0.85 · standing height inside the window.
std::vector<SegmentWindow> segmentWindows(const MotionTrack& track, const std::string& category, int stride = 10,
                                          float minDistance = 0.5f);

/// Canonical frame of a body: origin = pelvis projected to the floor (y = 0), heading = the
/// body's heading. `restPelvis` is J0(β) (BodyWorkspace::restJoints row 0).
struct CanonicalFrame {
  Vec3 origin = Vec3::Zero();
  float headingDeg = 0;
};
CanonicalFrame canonicalFrameOf(const BodyParams& start, const Vec3& restPelvis);
/// Rigidly moves body parameters into / out of a canonical frame (SMPL-X transl semantics: the
/// pelvis is at J0 + t, the body turns about it). Exact inverses up to float rounding.
BodyParams toCanonicalParams(const BodyParams& p, const CanonicalFrame& f, const Vec3& restPelvis);
BodyParams fromCanonicalParams(const BodyParams& p, const CanonicalFrame& f, const Vec3& restPelvis);
/// Body vector (t, r, p = prior.encodeMean(pose), h) of parameters.
BodyVec bodyVector(const BodyParams& p, const PosePrior& prior);
/// The inverse: parameters of a body vector (pose = prior.decodePose(p), clean 6D) with β.
BodyParams bodyParamsOf(const float* bodyVec65, const PosePrior& prior, const Eigen::Matrix<float, kBetas, 1>& beta);

// ------------------------------------------------------------------ scene pairing

/// One object of a recipe: an axis box in its own frame (footprint centred at (x, z), bottom at
/// y, turned by headingDeg about +Y), dims = (width x, height y, depth z). Seats: type chair,
/// sofa, bench, stool (solid seat block; chair and sofa add a backrest slab behind it when it
/// clears the body). Others: floor, wall, platform, table, cabinet, shelf.
struct RecipeObject {
  std::string type;
  Vec3 dims = Vec3::Zero();
  Vec3 pos = Vec3::Zero();   ///< footprint centre x, bottom y, centre z
  float headingDeg = 0;
  float backHeight = 0;      ///< backrest height above the seat top (0 = none)
};
struct SceneRecipe {
  std::uint64_t seed = 0;
  std::vector<RecipeObject> objects;
  std::string seatType;      ///< requested seat type ("" if the clip never sits)
};

struct PairingOptions {
  float clearance = 0.15f;   ///< distractors / walls keep this far from the swept floor region
  int distractorsMin = 1, distractorsMax = 4;
};

/// Fits a recipe to a clip. Deterministic in (track, motion, seed, seatType).
/// Seats: Seated runs ≥ 0.5 s whose mean pelvis positions lie within 0.35 m of each other sat on
/// one object and get one seat. Per group, a `seatType` block turned to the longest run's mean
/// heading; its top at the median resting (Seated) gluteus height, lowered to the 5th percentile
/// of the gluteus height over the frames ±1.5 s around the runs whose pelvis is over the seat,
/// but never more than 2 cm (jitter included) below the highest resting gluteus, so no Seated
/// frame's gluteus hovers more than 2 cm above the top; then its front edge pulled back, its depth
/// and its width (down to 0.40 m) reduced until ≤ 20 body vertices (over all frames; within
/// ±1.5 s of the runs only those > 3 cm below the top, the sit-down dips) lie inside it.
/// Platforms: under each foot stance (≥ 10 frames, sole > 0.08 m, foot still) at the sole
/// height, dropped when > 20 body vertices (over all frames) below its top lie inside it.
/// Floor slab and four walls around the swept floor region + clearance + a random margin; 1–4
/// distractors placed at random, rejected when they touch the dilated swept region or each other.
SceneRecipe pairScene(const BodyModel& model, const Motion& motion, const MotionTrack& track,
                      const std::string& seatType, std::uint64_t seed, const PairingOptions& opts = {});

/// Triangle scene of a recipe (boxes; object categories = types; seats get Seat affordances).
Scene recipeScene(const SceneRecipe& recipe, const std::string& name);

/// Recipe ↔ JSON (the stored form).
std::string recipeToJson(const SceneRecipe& r);

/// Fit of a recipe measured with its scene's SDF (2 cm voxels) against the posed body vertices.
struct PairingMetrics {
  int seatedFrames = 0;
  int seatedFramesInContact = 0;    ///< lowest-|SDF| gluteus vertex within 3 cm of a surface
  double gluteusDistMeanM = 0;      ///< mean over seated frames of min |SDF| of gluteus vertices
  double gluteusDistMaxM = 0;
  double seatedPenetrationMean = 0; ///< fraction of vertices with SDF < −2 cm, mean over seated frames
  double seatedPenetrationMax = 0;
  int walkFrames = 0;
  double walkPenetrationMean = 0;   ///< fraction of vertices with SDF < 0, frames of walk/turn windows
  double walkPenetrationMax = 0;
  double walkFurniturePenetrationMean = 0;  ///< same, only vertices above y = 0.005 (not the floor)
  double walkFurniturePenetrationMax = 0;
  double allPenetrationMean = 0;    ///< fraction with SDF < −2 cm over every measured frame
};
/// Measures every `frameStep`-th frame. walkFrame[i] marks frames of walk/turn windows.
PairingMetrics measurePairing(const BodyModel& model, const Motion& motion, const MotionTrack& track,
                              const Scene& scene, const std::vector<char>& walkFrame, int frameStep = 3);

// ------------------------------------------------------------------ build

struct DatasetOptions {
  std::string dataDir;                 ///< folder holding mocap/cmu (and scenes/furniture)
  std::string posePriorPath;           ///< models/pose_prior.safetensors
  int pairings = 2;                    ///< scene pairings per clip and mirror
  std::uint64_t seed = 1;
  int points = 1024;                   ///< crop points per sample and pairing
  int subgoalStride = 10, segmentStride = 10;
  bool mirror = true;
  std::vector<std::string> onlyFiles;  ///< non-empty: only these manifest files (e.g. "mb_friendly/75_18.bvh")
  int threads = 2;
};

struct DatasetResult {
  std::string bytes;                   ///< the safetensors file
  std::string statsJson;               ///< counts, hours, pairing metrics
  int segments = 0, subgoals = 0, recipes = 0, clips = 0;
};

/// Builds the dataset. Tensors (float32):
///   segments.body [S, 62, 65] (canonical to the start), segments.beta [S, 10],
///   segments.frame [S, 4] (origin x, y, z, heading deg of the canonical frame in the recipe's world),
///   segments.info [S, 5] (clip, mirrored, start frame, class, split),
///   segments.recipe [S, K], segments.points [S, K, P, 3] (canonical frame of the start);
///   subgoals.body [G, 65] (in the crop frame), subgoals.beta [G, 10], subgoals.frame [G, 4],
///   subgoals.info [G, 5] (clip, mirrored, frame, state, split), subgoals.recipe [G, K],
///   subgoals.points [G, K, P, 3].
/// Every clip gets cleanFloorContact after retargeting (before mirroring); the stats report its
/// totals ("floor_cleanup") and each clip's counts ("clips").
/// Metadata: "format" = "longmotion-dataset-1", "options", "clips", "recipes" (JSON arrays),
/// "classes", "states", "stats". progress(done, total, clip) is called per clip (may be null).
/// Same options → same bytes. Throws lm::Error naming the input for a missing data folder,
/// unknown --only file, or options out of range.
DatasetResult buildDataset(const DatasetOptions& opts,
                           void (*progress)(int done, int total, const std::string& clip) = nullptr);

}  // namespace lm
