// PosePrior (see pose_prior.h).
#include "longmotion/pose_prior.h"
#include "longmotion/portable_math.h"

#include <cmath>

#include "longmotion/nn/ops.h"
#include "longmotion/nn/safetensors.h"
#include "longmotion/rotations.h"

namespace lm {

namespace {
constexpr float kSlope = 0.2f;  // VPoser's LeakyReLU slope
}

PosePrior::PosePrior(uint64_t seed) {
  nn::Rng rng(seed);
  enc1_ = nn::Linear(params_, "pose_prior.enc1", kPoseDim, 512, rng);
  enc2_ = nn::Linear(params_, "pose_prior.enc2", 512, 512, rng);
  mu_ = nn::Linear(params_, "pose_prior.mu", 512, kPoseLatent, rng);
  logvar_ = nn::Linear(params_, "pose_prior.logvar", 512, kPoseLatent, rng);
  dec1_ = nn::Linear(params_, "pose_prior.dec1", kPoseLatent, 512, rng);
  dec2_ = nn::Linear(params_, "pose_prior.dec2", 512, 512, rng);
  dec3_ = nn::Linear(params_, "pose_prior.dec3", 512, kPoseDim, rng);
}

void PosePrior::load(const std::string& path) { nn::loadParams(params_, path); }
void PosePrior::loadBytes(const std::string& bytes, const std::string& source) { nn::decodeParams(params_, bytes, source); }
void PosePrior::save(const std::string& path, bool float16) const {
  nn::saveParams(params_, path, float16 ? nn::Dtype::F16 : nn::Dtype::F32);
}

void PosePrior::encode(nn::Tape& t, nn::Var x, nn::Var& mu, nn::Var& logvar) const {
  nn::Var h = nn::leakyRelu(enc1_(t, x), kSlope);
  h = nn::leakyRelu(enc2_(t, h), kSlope);
  mu = mu_(t, h);
  logvar = logvar_(t, h);
}

nn::Var PosePrior::decode(nn::Tape& t, nn::Var z) const {
  nn::Var h = nn::leakyRelu(dec1_(t, z), kSlope);
  h = nn::leakyRelu(dec2_(t, h), kSlope);
  return dec3_(t, h);
}

nn::Var PosePrior::decodeFrozen(nn::Tape& t, nn::Var z) const {
  auto layer = [&](const nn::Linear& l, nn::Var x) {
    return nn::linear(x, t.constantRef(l.weight->value), t.constantRef(l.bias->value));
  };
  nn::Var h = nn::leakyRelu(layer(dec1_, z), kSlope);
  h = nn::leakyRelu(layer(dec2_, h), kSlope);
  return layer(dec3_, h);
}

Eigen::Matrix<float, kPoseLatent, 1> PosePrior::encodeMean(const Eigen::Matrix<float, kPoseDim, 1>& pose) const {
  nn::Tape t;
  nn::Tensor x(nn::Shape{1, kPoseDim});
  for (int i = 0; i < kPoseDim; ++i) x.ptr()[i] = pose[i];
  nn::Var mu, lv;
  encode(t, t.constant(x), mu, lv);
  Eigen::Matrix<float, kPoseLatent, 1> z;
  for (int i = 0; i < kPoseLatent; ++i) z[i] = mu.value().ptr()[i];
  return z;
}

Eigen::Matrix<float, kPoseDim, 1> PosePrior::decodePose(const Eigen::Matrix<float, kPoseLatent, 1>& z) const {
  nn::Tape t;
  nn::Tensor x(nn::Shape{1, kPoseLatent});
  for (int i = 0; i < kPoseLatent; ++i) x.ptr()[i] = z[i];
  nn::Var y = decode(t, t.constant(x));
  Eigen::Matrix<float, kPoseDim, 1> p;
  for (int j = 0; j < kBodyJoints; ++j) {
    const Mat3 R = rot6dToMatrix(y.value().ptr() + 6 * j);
    matrixToRot6d<float>(R, p.data() + 6 * j);
  }
  return p;
}

double meanJointAngle(const Eigen::Matrix<float, kPoseDim, 1>& a, const Eigen::Matrix<float, kPoseDim, 1>& b) {
  double s = 0;
  for (int j = 0; j < kBodyJoints; ++j) {
    const Mat3d Ra = rot6dToMatrix(a.data() + 6 * j).cast<double>();
    const Mat3d Rb = rot6dToMatrix(b.data() + 6 * j).cast<double>();
    s += matrixToAxisAngle<double>(Mat3d(Ra.transpose() * Rb)).norm();
  }
  return s / kBodyJoints;
}

Eigen::Vector4d limbFlexionDeg(const Eigen::Matrix<float, kPoseDim, 1>& pose) {
  auto R = [&](int joint) { return Mat3d(rot6dToMatrix(pose.data() + 6 * (joint - 1)).cast<double>()); };
  const double deg = 180.0 / M_PI;
  Eigen::Vector4d f;
  for (int s = 0; s < 2; ++s) {
    // knee: the shank (rest direction −y) bends backward (−z) — a positive rotation about +x
    const Vec3d d = R(4 + s) * Vec3d(0, -1, 0);
    f[s] = pm::atan2(-d.z(), -d.y()) * deg;
    // elbow: the forearm (rest ±x in the T-pose) bends toward the front (+z)
    const double sx = s == 0 ? 1.0 : -1.0;
    const Vec3d e = R(18 + s) * Vec3d(sx, 0, 0);
    f[2 + s] = pm::atan2(e.z(), sx * e.x()) * deg;
  }
  return f;
}

}  // namespace lm
