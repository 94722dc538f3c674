// longmotion — BodyModel: the parametric body in SMPL-X form.
//
// Model/Data split: a BodyModel is immutable and shared; a BodyWorkspace holds every buffer
// one evaluation needs, so evaluating a pose allocates nothing. Algorithms are free functions.
//
//   forward:  v_shaped = T + S β                     (shape blend)
//             J        = J_reg · v_shaped            (joint regression, before correctives)
//             v_posed  = v_shaped + P · f(R)         (optional pose correctives)
//             G_i      = G_parent(i) · [R_i | J_i − J_parent(i)]   (forward kinematics)
//             v        = Σ_k w_vk A_k [v_posed; 1] + t,  A_k = G_k · [I | −J_k]   (sparse LBS)
//   joints returned are G translations + t (they include the global rotation).
//
// Parameters: t (3), r (6D, global orientation), 21 body-joint rotations (6D each,
// joints 1..21 in SMPL-X order), hand PCA h (12 left + 12 right), β (10). Jaw and eyes stay at
// identity. A hand joint's local rotation is exp(mean + Σ h_k basis_k) per SMPL-X.
#pragma once
#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <array>
#include <map>
#include <string>
#include <vector>

#include "longmotion/common.h"

namespace lm {

constexpr int kJoints = 55;      ///< SMPL-X joints
constexpr int kBodyJoints = 21;  ///< joints 1..21, the ones the pose prior models
constexpr int kBetas = 10;       ///< shape components kept
constexpr int kHandPca = 12;     ///< PCA coefficients per hand (Wang et al.)
constexpr int kHandJoints = 15;  ///< finger joints per hand
constexpr int kPoseFeatures = 9 * (kJoints - 1);  ///< 486 = pose corrective inputs
constexpr int kMaxInfluences = 4;

/// SMPL-X joint names and parents, in pose-vector order.
extern const std::array<const char*, kJoints> kJointNames;
extern const std::array<int, kJoints> kJointParents;
/// First joint index of the left / right hand (left_index1 = 25, right_index1 = 40).
constexpr int kLeftHandFirst = 25, kRightHandFirst = 40;

using HandBasis = Eigen::Matrix<float, kHandPca, 3 * kHandJoints, Eigen::RowMajor>;
using HandPose = Eigen::Matrix<float, 3 * kHandJoints, 1>;

struct BodyModel {
  std::string name;                 ///< "mannequin" or "smplx:<file>"
  Points vTemplate;                 ///< V×3 rest vertices at β = 0
  Eigen::MatrixXf shapeDirs;        ///< 3V × kBetas, row 3v + axis
  Eigen::MatrixXf poseDirs;         ///< 3V × 486 pose correctives, or empty (none)
  Eigen::SparseMatrix<float, Eigen::RowMajor> jointRegressor;  ///< kJoints × V
  Eigen::Matrix<int, Eigen::Dynamic, kMaxInfluences, Eigen::RowMajor> skinJoints;    ///< V×4
  Eigen::Matrix<float, Eigen::Dynamic, kMaxInfluences, Eigen::RowMajor> skinWeights; ///< V×4, rows sum to 1; unused slots weight 0
  Faces faces;                      ///< F×3, counter-clockwise seen from outside
  HandBasis handBasisLeft, handBasisRight;  ///< rows = components, 45 = 15 joints × axis-angle
  HandPose handMeanLeft, handMeanRight;     ///< added to the PCA pose (relaxed hand at h = 0)
  std::map<std::string, std::vector<int>> contactParts;  ///< named vertex sets (contact term E_cont)

  int numVertices() const { return static_cast<int>(vTemplate.rows()); }
  bool hasCorrectives() const { return poseDirs.size() > 0; }
};

/// Per-frame body parameters. Defaults are the rest pose (identity rotations, zero hands, β = 0).
struct BodyParams {
  Vec3 t = Vec3::Zero();
  Vec6 r = identity6d();
  Eigen::Matrix<float, 6 * kBodyJoints, 1> pose = identityPose();
  Eigen::Matrix<float, 2 * kHandPca, 1> hands = Eigen::Matrix<float, 2 * kHandPca, 1>::Zero();
  Eigen::Matrix<float, kBetas, 1> beta = Eigen::Matrix<float, kBetas, 1>::Zero();

  static Vec6 identity6d() { Vec6 x; x << 1, 0, 0, 1, 0, 0; return x; }
  static Eigen::Matrix<float, 6 * kBodyJoints, 1> identityPose() {
    Eigen::Matrix<float, 6 * kBodyJoints, 1> p;
    for (int j = 0; j < kBodyJoints; ++j) p.segment<6>(6 * j) = identity6d();
    return p;
  }
};

/// Gradient of a scalar with respect to the parameters (same layout as BodyParams).
struct BodyGrad {
  Vec3 t = Vec3::Zero();
  Vec6 r = Vec6::Zero();
  Eigen::Matrix<float, 6 * kBodyJoints, 1> pose = Eigen::Matrix<float, 6 * kBodyJoints, 1>::Zero();
  Eigen::Matrix<float, 2 * kHandPca, 1> hands = Eigen::Matrix<float, 2 * kHandPca, 1>::Zero();
  Eigen::Matrix<float, kBetas, 1> beta = Eigen::Matrix<float, kBetas, 1>::Zero();
};

using Affine34 = Eigen::Matrix<float, 3, 4>;

/// Every buffer of one evaluation. Create with makeWorkspace(model); reuse across frames.
struct BodyWorkspace {
  // shape stage (recomputed when β changes)
  Eigen::Matrix<float, kBetas, 1> shapedBeta;
  bool shapeValid = false;
  Points vShaped;                          ///< V×3
  Eigen::Matrix<float, kJoints, 3, Eigen::RowMajor> restJoints;  ///< J(β), before posing
  // pose stage
  std::array<Mat3, kJoints> localR;        ///< R_i
  std::array<Vec3, 2 * kHandJoints> handAxisAngle;  ///< per finger joint (left 15, right 15)
  std::array<Mat3, kJoints> globalR;       ///< rotation part of G_i
  std::array<Vec3, kJoints> globalT;       ///< translation part of G_i (before + t)
  std::array<Affine34, kJoints> skin;      ///< A_i
  Eigen::Matrix<float, kPoseFeatures, 1> poseFeature;
  Points vPosed;                           ///< V×3 rest vertices with correctives
  Points vertices;                         ///< V×3 output (posed, + t)
  Eigen::Matrix<float, kJoints, 3, Eigen::RowMajor> joints;  ///< output joints (posed, + t)
  bool correctivesApplied = false;
  bool verticesComputed = false;
  // backward scratch
  std::array<Mat3, kJoints> dGlobalR, dSkinR;
  std::array<Vec3, kJoints> dGlobalT, dSkinT;
  Points dPosed;                           ///< V×3
  Points dShaped;                          ///< V×3 (β gradient only)
};

/// Allocates a workspace sized for the model (the only allocation of the evaluation path).
BodyWorkspace makeWorkspace(const BodyModel& model);

struct ForwardOptions {
  bool vertices = true;     ///< false: joints only (no skinning)
  bool correctives = true;  ///< apply poseDirs when the model has them
  /// Reference / benchmark path: skin with these dense V×J weights instead of the sparse ones.
  const Eigen::MatrixXf* denseWeights = nullptr;
};

/// Shape stage only: v_shaped and J(β) into ws (cached; a no-op when β is unchanged).
void shapeBody(const BodyModel& model, const Eigen::Matrix<float, kBetas, 1>& beta, BodyWorkspace& ws);

/// Local joint rotations R_i from the parameters (6D decode, hand PCA + mean → axis-angle).
void localRotations(const BodyModel& model, const BodyParams& p, BodyWorkspace& ws);

/// Full forward pass; results in ws.joints and (if opts.vertices) ws.vertices.
void bodyForward(const BodyModel& model, const BodyParams& p, BodyWorkspace& ws,
                 const ForwardOptions& opts = {});

/// Backward pass after bodyForward with the same params: given dL/dvertices (V×3, or null) and
/// dL/djoints (55×3, or null), writes the gradient into `grad` (overwrites). The β gradient is
/// computed only if wantBeta (it costs a pass over the shape basis). Pass the same
/// denseWeights as the forward pass used (or null for the sparse path).
void bodyBackward(const BodyModel& model, const BodyParams& p, BodyWorkspace& ws,
                  const Points* dVertices, const Eigen::Matrix<float, kJoints, 3, Eigen::RowMajor>* dJoints,
                  BodyGrad& grad, bool wantBeta = false, const Eigen::MatrixXf* denseWeights = nullptr);

/// Dense V×J weight matrix from the sparse one.
Eigen::MatrixXf denseSkinWeights(const BodyModel& model);

/// Vertex normals (area-weighted) of a V×3 point set with the model's faces.
Points vertexNormals(const Points& vertices, const Faces& faces);

/// Structural checks (sizes, finite values, weight sums, indices in range); throws lm::Error
/// naming `what` and the first problem found.
void validateBodyModel(const BodyModel& model, const std::string& what);

/// Stature: top-of-head minus lowest vertex (y) of the rest body at β.
float stature(const BodyModel& model, const Eigen::Matrix<float, kBetas, 1>& beta);

/// Named contact vertex sets derived by region from dominant skinning joint, rest position and
/// surface normal: left_foot_sole, right_foot_sole, gluteus, back, thighs, left_hand, right_hand.
/// Used for SMPL-X bodies and the mannequin alike.
std::map<std::string, std::vector<int>> deriveContactParts(const BodyModel& model);

}  // namespace lm
