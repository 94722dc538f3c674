// longmotion — PosePrior: our VPoser-like pose VAE.
//
// 126-d body pose (joints 1..21, 6D each, rotations.h layout) ↔ 32-d latent p:
//   encoder 126 → 512 → 512 → (μ, log σ²) 32,  decoder 32 → 512 → 512 → 126,
// LeakyReLU(0.2) between layers. The decoder's raw 6D output is mapped to rotations by
// Gram-Schmidt (rot6dToMatrix) wherever a pose is used, as VPoser does.
// Parameter names: "pose_prior.enc1/enc2/mu/logvar/dec1/dec2/dec3.{weight,bias}".
#pragma once
#include <string>

#include "longmotion/body_model.h"
#include "longmotion/nn/layers.h"
#include "longmotion/nn/tape.h"

namespace lm {

constexpr int kPoseDim = 6 * kBodyJoints;  ///< 126
constexpr int kPoseLatent = 32;

class PosePrior {
 public:
  /// Randomly initialized (PyTorch defaults) from seed.
  explicit PosePrior(uint64_t seed = 1);
  PosePrior(const PosePrior&) = delete;
  PosePrior& operator=(const PosePrior&) = delete;

  /// Loads weights (safetensors, F32 or F16) by name; throws lm::Error naming the file.
  void load(const std::string& path);
  void loadBytes(const std::string& bytes, const std::string& source);
  void save(const std::string& path, bool float16 = true) const;

  // --- graph building (training, and gradients through the decoder for the optimizer)
  /// x [B, 126] → (μ, log σ²) each [B, 32].
  void encode(nn::Tape& t, nn::Var x, nn::Var& mu, nn::Var& logvar) const;
  /// z [B, 32] → raw 6D [B, 126].
  nn::Var decode(nn::Tape& t, nn::Var z) const;
  /// The same decoder with its weights read in place as constants (Tape::constantRef): gradients
  /// reach z only, nothing accumulates in the prior's parameters (so a const prior shared by
  /// several optimizations stays untouched). The prior must outlive the tape's backward pass.
  nn::Var decodeFrozen(nn::Tape& t, nn::Var z) const;

  // --- one pose at a time (allocation per call; for data preparation and tools)
  /// Latent mean of a 126-d 6D pose.
  Eigen::Matrix<float, kPoseLatent, 1> encodeMean(const Eigen::Matrix<float, kPoseDim, 1>& pose) const;
  /// Decoded pose as clean 6D (each joint's 6D re-encoded from its Gram-Schmidt rotation).
  Eigen::Matrix<float, kPoseDim, 1> decodePose(const Eigen::Matrix<float, kPoseLatent, 1>& z) const;

  nn::ParamStore& params() { return params_; }
  const nn::ParamStore& params() const { return params_; }

 private:
  nn::ParamStore params_;
  nn::Linear enc1_, enc2_, mu_, logvar_, dec1_, dec2_, dec3_;
};

/// Mean angle (radians) between the 21 joint rotations of two 126-d 6D poses.
double meanJointAngle(const Eigen::Matrix<float, kPoseDim, 1>& a, const Eigen::Matrix<float, kPoseDim, 1>& b);

/// Knee and elbow flexion (degrees; positive = the natural bending direction) of a 6D pose:
/// [left knee, right knee, left elbow, right elbow]. Below −10° counts as hyperextension.
Eigen::Vector4d limbFlexionDeg(const Eigen::Matrix<float, kPoseDim, 1>& pose);

}  // namespace lm
