// longmotion — evaluation metrics. Definitions, units and formulas are
// written down in docs/metrics.md; this header states each function's contract.
//
// Layout: a sequence of point sets is a PointSeq = std::vector<Points>, one N×3 row-major array
// per frame (joints or vertices, metres, world frame, +Y up). Every frame of one sequence has the
// same N; two sequences compared with each other have the same frame count and N.
// Free functions, no state. Bad input (empty, mismatched sizes, non-finite values, bad
// parameters) throws lm::Error with one line naming the metric and the problem.
#pragma once
#include <Eigen/Core>
#include <string>
#include <vector>

#include "longmotion/body_model.h"
#include "longmotion/common.h"
#include "longmotion/retarget.h"
#include "longmotion/scene_sdf.h"

namespace lm {

/// One N×3 point array per frame.
using PointSeq = std::vector<Points>;

constexpr int kMetricBodyJoints = 22;       ///< MPJPE default: pelvis + the 21 body joints
constexpr float kContactThresholdM = 0.01f; ///< the paper's modified contact score threshold
constexpr float kSkateHeightM = 0.03f;      ///< foot skating height threshold H
constexpr float kSitThresholdM = 0.05f;     ///< sit success: gluteus within 5 cm of the seat
constexpr float kSitMinAboveFloorM = 0.15f; ///< sit success: lowest gluteus vertex this far above the floor

// ------------------------------------------------------------------ posing helper

/// Joints (55×3) and, if withVertices, vertices (V×3) of every frame of a motion on a body.
struct PosedMotion {
  PointSeq joints, vertices;
};
PosedMotion poseMotion(const BodyModel& model, const Motion& motion, bool withVertices = true);

// ------------------------------------------------------------------ reconstruction

/// Mean absolute difference × 100 over all elements of two equally sized matrices
/// (frames × D; any D). The paper's "ℓ1 (×100)".
double meanAbsX100(const Eigen::MatrixXf& pred, const Eigen::MatrixXf& gt);

/// ℓ1 ×100 per part of the 65-d body vector (dataset.h: t 0–2, 6D r 3–8, pose-prior latent p
/// 9–40, hands h 41–64); pred and gt are frames × 65.
struct BodyVectorL1 {
  double t = 0, r = 0, p = 0, h = 0;
};
BodyVectorL1 bodyVectorL1x100(const Eigen::MatrixXf& pred, const Eigen::MatrixXf& gt);

/// MPJPE in millimetres: mean over frames and over the first `joints` rows of each frame of the
/// Euclidean distance pred − gt, × 1000. joints = kMetricBodyJoints (22 body joints, default)
/// or −1 for every row (55 with hands, jaw, eyes). Frames need ≥ `joints` rows.
double mpjpeMm(const PointSeq& pred, const PointSeq& gt, int joints = kMetricBodyJoints);

/// MPVPE in millimetres: mean per-vertex Euclidean distance over all rows and frames, × 1000.
double mpvpeMm(const PointSeq& pred, const PointSeq& gt);

/// Neighbour v2v distance (paper Table 5), ×100 (cm). `segment` is a generated segment's vertex
/// sequence with the input start body as frame 0 and the input end body as the last frame
/// (start, in-betweens, end; ≥ 3 frames): ½ (mean_v |S1 − S0| + mean_v |S_{F−2} − S_{F−1}|) × 100,
/// i.e. how far the first / last generated frame lies from the input start / end body.
double neighbourV2vX100(const PointSeq& segment);

// ------------------------------------------------------------------ in scene

struct SceneScores {
  double nonCollision = 0;    ///< mean over frames of the fraction of vertices with SDF ≥ 0
  double contact = 0;         ///< fraction of frames whose minimum vertex SDF < contactThreshold
  double penetrationMean = 0; ///< mean over frames of Σ_v |min(SDF(v), 0)| (metres, summed over vertices)
  double penetrationMax = 0;  ///< max over frames of the same sum
};
/// Scores a vertex sequence against a scene's SDF (one trilinear lookup per vertex and frame).
SceneScores sceneScores(const SceneSDF& sdf, const PointSeq& vertices,
                        float contactThreshold = kContactThresholdM);

// ------------------------------------------------------------------ naturalness

/// Foot skating (DART / GMD style), m/s, on tracked foot points: footPoints[f] is K×3, row k =
/// foot k's point at frame f (e.g. toe joints). For each foot and consecutive frames:
///   s = |Δxz| · fps · (2 − 2^clamp(h / H, 0, 1)),  h = ½ (y_f + y_{f+1}) − floorY,
/// averaged over feet and frame pairs. A planted foot scores 0; a foot sliding at speed u at
/// height h scores u · (2 − 2^(h/H)); above H it does not count. 0 for a single frame.
double footSkatingMps(const PointSeq& footPoints, float fps, float floorY = 0.0f,
                      float heightThreshold = kSkateHeightM);

/// Same on body vertices: feet = one vertex list per foot (e.g. model.contactParts
/// "left_foot_sole", "right_foot_sole"). For each foot and frame pair the tracked point is the
/// foot's lowest vertex at frame f followed to frame f+1 (the same vertex), so heel-to-toe
/// rolling does not count as a slide.
double footSkatingMps(const PointSeq& vertices, const std::vector<std::vector<int>>& feet, float fps,
                      float floorY = 0.0f, float heightThreshold = kSkateHeightM);

/// Mean jerk magnitude, m/s³: third finite difference x_{f+3} − 3x_{f+2} + 3x_{f+1} − x_f of every
/// row (joint), × fps³, Euclidean norm, averaged over rows and the F − 3 windows. Needs ≥ 4 frames.
double meanJerk(const PointSeq& joints, float fps);

/// Goal reach error, m: distance on the floor (x, z) from the final pelvis to the goal (x, z).
double goalErrorM(const Vec3& finalPelvis, const Eigen::Vector2f& goalXZ);

/// Sit success at the end frame: the gluteus vertices' minimum SDF m satisfies |m| ≤ threshold
/// (touching the seat within `threshold`, neither floating nor sunk deeper) and the lowest
/// gluteus vertex is ≥ minAboveFloor above floorY (sitting on the floor does not count).
struct SitCheck {
  bool success = false;
  double minSdf = 0;        ///< minimum gluteus SDF (m)
  double heightAboveFloor = 0;  ///< lowest gluteus vertex y − floorY (m)
};
SitCheck sitCheck(const SceneSDF& sdf, const Points& endVertices, const std::vector<int>& gluteus,
                  float floorY, float threshold = kSitThresholdM, float minAboveFloor = kSitMinAboveFloorM);

/// Diversity APD, m: mean over the N(N−1)/2 pairs of samples of the mean per-point Euclidean
/// distance (over frames and rows). Samples are joint sequences or single-frame bodies, all the
/// same shape; needs ≥ 2 samples. (Per-point mean, not DLow's norm of the flattened sequence.)
double apdM(const std::vector<PointSeq>& samples);

}  // namespace lm
