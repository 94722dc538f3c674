// longmotion — GLB export (tinygltf 2.7): skinned bodies with animation, plus static meshes.
//
// A GlbBody is one skinned mesh: rest vertices of the shaped body (β applied), a joint node
// hierarchy whose rest local translations are J_i − J_parent(i) (root: J_0), inverse bind
// matrices translate(−J_i) (the rest pose has identity rotations), ≤ 4 weights per vertex, and,
// when it has frames, one animation clip: per-joint local rotations (quaternions) and the root
// node translation J_0 + t per frame (LINEAR interpolation, times = frame / fps).
// Files load in three.js and pass the Khronos glTF validator with 0 errors.
#pragma once
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "longmotion/body_model.h"

namespace lm {

struct GlbBody {
  std::string name = "body";
  Points restVertices;   ///< V×3, shaped rest pose (model frame)
  Eigen::Matrix<float, kJoints, 3, Eigen::RowMajor> restJoints;  ///< J(β)
  Faces faces;
  Eigen::Matrix<int, Eigen::Dynamic, kMaxInfluences, Eigen::RowMajor> skinJoints;
  Eigen::Matrix<float, Eigen::Dynamic, kMaxInfluences, Eigen::RowMajor> skinWeights;
  Eigen::Vector4f color{0.78f, 0.62f, 0.50f, 1.0f};  ///< base color (linear RGBA)
  float fps = 30.0f;
  /// frames × kJoints local rotations, frame-major; empty = static rest pose.
  std::vector<Eigen::Quaternionf> rotations;
  /// frames × 3 translation parameter t per frame (same frame count as rotations / kJoints).
  Points translations;
  int frames() const { return static_cast<int>(translations.rows()); }
};

struct GlbStaticMesh {
  std::string name = "mesh";
  Points positions;  ///< N×3 world positions
  Faces faces;
  Eigen::Vector4f color{0.7f, 0.7f, 0.7f, 1.0f};
};

struct GlbContent {
  std::vector<GlbBody> bodies;
  std::vector<GlbStaticMesh> meshes;
  std::string animationName = "motion";
};

/// A GlbBody for `model` shaped by beta, animated by the per-frame parameters (may be empty:
/// static rest body). Local rotations come from localRotations(); frames use params[i].t.
GlbBody makeGlbBody(const BodyModel& model, const Eigen::Matrix<float, kBetas, 1>& beta,
                    const std::vector<BodyParams>& frames, float fps, const std::string& name);

/// Encodes the content as a binary glTF (GLB) byte string. Throws lm::Error on inconsistent input.
std::string encodeGlb(const GlbContent& content);

/// encodeGlb + atomic write (temporary file, then rename). Throws lm::Error naming the path.
void writeGlb(const std::string& path, const GlbContent& content);

}  // namespace lm
