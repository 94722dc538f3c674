// Test helper: a small synthetic BodyModel with the SMPL-X joint tree (no mannequin needed).
// One octahedron per joint (6 vertices, 8 faces) around a rest skeleton laid out as a rough
// T-pose; each vertex weighted to its joint (and, with seeded weights, up to 3 more joints);
// J_regressor = mean of each joint's 6 vertices (exact at β = 0); deterministic random shape
// basis, pose correctives (optional) and hand basis/mean.
#pragma once
#include <Eigen/Geometry>
#include <random>

#include "longmotion/body_model.h"

namespace synth {

inline lm::BodyModel syntheticBody(bool correctives = true, uint32_t seed = 1) {
  using namespace lm;
  std::mt19937 g(seed);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  BodyModel m;
  m.name = "synthetic";
  // rest joints: children offset from the parent by a direction depending on the joint
  std::array<Vec3, kJoints> J;
  J[0] = Vec3(0, 0.95f, 0);
  for (int j = 1; j < kJoints; ++j) {
    const std::string n = kJointNames[size_t(j)];
    float side = n.rfind("left", 0) == 0 ? 1.f : n.rfind("right", 0) == 0 ? -1.f : 0.f;
    Vec3 d;
    if (n.find("hip") != std::string::npos) d = Vec3(0.09f * side, -0.08f, 0);
    else if (n.find("knee") != std::string::npos || n.find("ankle") != std::string::npos) d = Vec3(0, -0.4f, 0);
    else if (n.find("foot") != std::string::npos) d = Vec3(0, -0.05f, 0.12f);
    else if (n.find("collar") != std::string::npos) d = Vec3(0.08f * side, 0.1f, 0);
    else if (n.find("shoulder") != std::string::npos) d = Vec3(0.1f * side, 0, 0);
    else if (n.find("elbow") != std::string::npos || n.find("wrist") != std::string::npos) d = Vec3(0.26f * side, 0, 0);
    else if (side != 0) d = Vec3(0.03f * side, 0, 0.01f * float(j % 5) - 0.02f);  // fingers, eyes
    else d = Vec3(0, 0.12f, 0.01f);  // spine, neck, head, jaw
    J[size_t(j)] = J[size_t(kJointParents[size_t(j)])] + d;
  }
  const int V = 6 * kJoints;
  m.vTemplate.resize(V, 3);
  m.faces.resize(8 * kJoints, 3);
  m.skinJoints.resize(V, kMaxInfluences);
  m.skinWeights.resize(V, kMaxInfluences);
  const float r = 0.015f;
  const Vec3 dirs[6] = {Vec3(1, 0, 0), Vec3(-1, 0, 0), Vec3(0, 1, 0), Vec3(0, -1, 0), Vec3(0, 0, 1), Vec3(0, 0, -1)};
  // octahedron faces, counter-clockwise seen from outside
  const int tri[8][3] = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4}, {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  std::vector<Eigen::Triplet<float>> reg;
  for (int j = 0; j < kJoints; ++j) {
    for (int k = 0; k < 6; ++k) {
      const int v = 6 * j + k;
      m.vTemplate.row(v) = (J[size_t(j)] + r * dirs[k]).transpose();
      reg.emplace_back(j, v, 1.f / 6.f);
      // weights: own joint dominant, parent and grandparent (if any) smaller, one random slot
      const int p = kJointParents[size_t(j)], gp = p >= 0 ? kJointParents[size_t(p)] : -1;
      float w0 = 0.6f + 0.1f * float(k % 3), w1 = p >= 0 ? 0.25f : 0.f, w2 = gp >= 0 ? 0.1f : 0.f;
      float w3 = 0.05f * float(k % 2);
      int j3 = static_cast<int>(g() % kJoints);
      if (j3 == j || j3 == p || j3 == gp) w3 = 0.f;
      float s = w0 + w1 + w2 + w3;
      m.skinJoints.row(v) << j, p >= 0 ? p : 0, gp >= 0 ? gp : 0, w3 > 0 ? j3 : 0;
      m.skinWeights.row(v) << w0 / s, w1 / s, w2 / s, w3 / s;
    }
    for (int f = 0; f < 8; ++f) m.faces.row(8 * j + f) << 6 * j + tri[f][0], 6 * j + tri[f][1], 6 * j + tri[f][2];
  }
  m.jointRegressor.resize(kJoints, V);
  m.jointRegressor.setFromTriplets(reg.begin(), reg.end());
  m.shapeDirs.resize(3 * V, kBetas);
  for (int i = 0; i < 3 * V; ++i)
    for (int b = 0; b < kBetas; ++b) m.shapeDirs(i, b) = 0.01f * u(g);
  if (correctives) {
    m.poseDirs.resize(3 * V, kPoseFeatures);
    for (int i = 0; i < 3 * V; ++i)
      for (int k = 0; k < kPoseFeatures; ++k) m.poseDirs(i, k) = 0.002f * u(g);
  }
  for (int i = 0; i < kHandPca; ++i)
    for (int k = 0; k < 3 * kHandJoints; ++k) {
      m.handBasisLeft(i, k) = 0.3f * u(g);
      m.handBasisRight(i, k) = 0.3f * u(g);
    }
  for (int k = 0; k < 3 * kHandJoints; ++k) {
    m.handMeanLeft[k] = 0.1f * u(g);
    m.handMeanRight[k] = 0.1f * u(g);
  }
  return m;
}

/// A few animated frames: small deterministic rotations of every body joint, a walk of t.
inline std::vector<lm::BodyParams> sampleFrames(int n, uint32_t seed = 2) {
  std::mt19937 g(seed);
  std::uniform_real_distribution<float> u(-0.4f, 0.4f);
  std::vector<lm::BodyParams> out;
  for (int f = 0; f < n; ++f) {
    lm::BodyParams p;
    p.t = lm::Vec3(0.02f * float(f), 0.f, 0.05f * float(f));
    auto rot6 = [&](lm::Vec6& x, float scale) {
      Eigen::AngleAxisf aa(scale * u(g), lm::Vec3(u(g), u(g) + 0.5f, u(g)).normalized());
      lm::Mat3 R = aa.toRotationMatrix();
      x << R(0, 0), R(0, 1), R(1, 0), R(1, 1), R(2, 0), R(2, 1);
    };
    lm::Vec6 r;
    rot6(r, 3.f);
    p.r = r;
    for (int j = 0; j < lm::kBodyJoints; ++j) {
      lm::Vec6 x;
      rot6(x, 1.f);
      p.pose.segment<6>(6 * j) = x;
    }
    for (int k = 0; k < 2 * lm::kHandPca; ++k) p.hands[k] = u(g);
    out.push_back(p);
  }
  return out;
}

}  // namespace synth
