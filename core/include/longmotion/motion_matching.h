// longmotion — MotionMatcher: walking along a route from captured walking, frame by frame.
//
// Motion matching (Clavet 2016; Holden et al. 2020): a database of captured walking frames (the
// train subjects' walks and turns and their mirror images, retargeted onto the body, poses in the
// pose prior's latent) is searched every few frames for the frame whose future root trajectory
// best matches the route ahead and whose feet and pelvis best continue the frame playing now.
// Playback goes on from the match; the jump is hidden by an offset that decays within a fraction
// of a second (inertialization). The root follows the captured root motion, pulled toward the
// route so that it stays on the walkable path, and ends at the route's end.
//
// Units: the database stores lengths divided by the captured body's standing pelvis height
// (restPelvis(β).y), so a body of any β walks with steps of its own size. Headings are radians
// about +Y, 0 = facing +Z (rotations.h).
//
// Runtime only: the database is built offline (motion_database_build.h) and read from a file.
#pragma once
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "longmotion/common.h"
#include "longmotion/dataset.h"
#include "longmotion/planner.h"

namespace lm {

/// Per-frame features: future root positions at +10/+20/+30 frames (x, z; 6), future facing
/// directions there (x, z; 6), ankle positions over the root's floor point (2 × 3), ankle
/// velocities (2 × 3), pelvis velocity (3) — all in the frame's heading frame, in pelvis heights
/// (per second for velocities).
constexpr int kMatchFeatures = 27;
constexpr int kMatchTrajectory = 12;   ///< the first 12 features: the root trajectory part
/// Per-frame playback data: pelvis height ratio (1), root tilt = R_y(−heading)·R as 6D (6), pose
/// latent (32), root motion to the next frame in the heading frame: dx, dz (pelvis heights),
/// dheading (radians) (3).
constexpr int kMatchFrame = 1 + 6 + kPoseLatent + 3;
/// The trajectory sample offsets (frames at 30 fps).
constexpr std::array<int, 3> kMatchTrajectoryFrames = {10, 20, 30};

/// Captured transitions played whole (not searched frame by frame): sitting down from standing and
/// standing up from a seat.
enum class TransitionKind { SitDown = 0, StandUp = 1 };
constexpr int kTransitionKinds = 2;
const char* transitionKindName(TransitionKind k);
/// Per transition frame: pelvis floor point x, z and height (pelvis heights), root rotation as 6D,
/// pose latent — in the transition's canonical frame: the seated end of it (the last frame of a
/// sit-down, the first of a stand-up) has its pelvis floor point at the origin, heading 0.
constexpr int kTransitionFrame = 3 + 6 + kPoseLatent;

struct TransitionClip {
  TransitionKind kind = TransitionKind::SitDown;
  std::string name;
  int frames = 0;
  float seatedHeight = 0;       ///< pelvis height of the seated frame (pelvis heights)
  std::vector<float> data;      ///< frames × kTransitionFrame
};

struct MotionDatabase {
  int frames = 0;
  std::vector<float> data;          ///< frames × kMatchFrame
  std::vector<float> features;      ///< frames × kMatchFeatures, normalized: (raw − mean) / scale
  std::vector<float> featureMean, featureScale;  ///< kMatchFeatures each; scale includes the weights
  std::vector<int> clipStart;       ///< first frame of every clip, then `frames` (clips < 2048 frames)
  std::vector<std::uint8_t> searchable;  ///< 1 where a search may jump to the frame
  std::vector<std::string> clipNames;
  std::vector<TransitionClip> transitions;
  std::string source;

  int clips() const { return int(clipStart.size()) - 1; }
  /// Index of the clip that holds frame f.
  int clipOf(int f) const;
  /// safetensors bytes (F16 tensors; clip names in the metadata) and back. fromBytes throws
  /// lm::Error naming `source` when a tensor is missing, shapes disagree or values are not finite.
  std::string toBytes() const;
  static MotionDatabase fromBytes(const std::string& bytes, const std::string& source);
  static MotionDatabase load(const std::string& path);
};

/// A transition of `kind` placed in the world, as body vectors at 30 fps: the clip whose seated
/// pelvis height is nearest `seatedPelvisHeight` (m above the floor) is moved so that its seated
/// frame's pelvis floor point is `seated` and faces `headingRad`, scaled to the body (restPelvis);
/// its standing frames stay at their captured height over the floor and its seated frames come to
/// `seatedPelvisHeight`, the difference following the captured descent (or rise). `chosen`
/// receives the clip index. Throws lm::Error when the database has no transition of that kind or
/// an input is not finite.
std::vector<BodyVec> placeTransition(const MotionDatabase& db, TransitionKind kind, const FloorXZ& seated, float headingRad,
                                     float seatedPelvisHeight, float floorY, const Vec3& restPelvis, int* chosen = nullptr);

struct LocomotionOptions {
  float cruiseSpeed = 1.2f;      ///< m/s along the route (captured walks: 1.0–1.4)
  float accel = 1.0f;            ///< m/s² when starting and stopping
  int searchInterval = 10;       ///< frames between database searches
  float blendHalflife = 0.12f;   ///< s: the inertialization offset halves in this time
  float lateralPull = 0.08f;     ///< per frame: the fraction of the root's distance off the route removed
  float headingPull = 0.04f;     ///< per frame: the fraction of the heading error to the route removed
  /// Variation between seeds: the cruise speed is scaled by 0.92–1.08 and the first frame is one
  /// of the 4 best matches for the standing start. 0 = none (speed as given, the best match).
  std::uint64_t seed = 0;
  std::optional<float> startHeadingRad;  ///< none: along the route
  std::optional<float> endHeadingRad;    ///< none: as the walk arrives
  /// A walk ends (then moved onto the route's end) after min(maxSeconds, length / 0.4 m/s + 6 s),
  /// or 2.5 s after first coming within 15 cm of the end, if it has not settled there before.
  float maxSeconds = 120;
};

struct LocomotionResult {
  std::vector<BodyVec> frames;   ///< world body vectors at 30 fps, hands zero
  int searches = 0, switches = 0;
  float endCorrectionM = 0;      ///< distance the last frames were moved to end exactly at the route's end
};

/// Walks `route` (floor points, ≥ 2, metres) on a floor at height floorY with a body whose rest
/// pelvis is `restPelvis` (restPelvis(model, β)): frame 0 stands at route.front(), the last frame
/// at route.back(). Deterministic (same inputs → same bits, natively and in WebAssembly).
/// Throws lm::Error when the database is empty, the route has fewer than 2 points or a value is
/// not finite.
LocomotionResult matchLocomotion(const MotionDatabase& db, const std::vector<FloorXZ>& route, float floorY,
                                 const Vec3& restPelvis, const LocomotionOptions& options = {});

}  // namespace lm
