// BodyModel forward/backward and the procedural mannequin's invariants.
#define BOOST_TEST_MODULE body
#include <boost/test/unit_test.hpp>
#include <cstdlib>
#include <random>

#include "longmotion/body_model.h"
#include "longmotion/mannequin.h"
#include "longmotion/rotations.h"

using namespace lm;
using Beta = Eigen::Matrix<float, kBetas, 1>;
using JointMat = Eigen::Matrix<float, kJoints, 3, Eigen::RowMajor>;

namespace {

const BodyModel& mannequin() {
  static const BodyModel m = buildMannequin();
  return m;
}

BodyParams randomParams(std::mt19937& rng, float scale = 0.5f) {
  std::normal_distribution<float> n(0, 1);
  BodyParams p;
  auto setRot = [&](float* x) {
    Vec3 w(n(rng), n(rng), n(rng));
    matrixToRot6d<float>(axisAngleToMatrix<float>(scale * w), x);
    for (int k = 0; k < 6; ++k) x[k] += 0.05f * n(rng);  // off the rotation manifold too
  };
  setRot(p.r.data());
  for (int j = 0; j < kBodyJoints; ++j) setRot(p.pose.data() + 6 * j);
  for (int k = 0; k < 2 * kHandPca; ++k) p.hands[k] = 0.8f * n(rng);
  for (int k = 0; k < kBetas; ++k) p.beta[k] = 0.7f * n(rng);
  p.t = Vec3(n(rng), 0.3f * n(rng), n(rng));
  return p;
}

// L = Σ G ⊙ vertices + Σ H ⊙ joints, accumulated in double
double loss(const BodyModel& m, const BodyParams& p, const Points& G, const JointMat& H, BodyWorkspace& ws,
            const ForwardOptions& o = {}) {
  bodyForward(m, p, ws, o);
  double L = 0;
  for (int v = 0; v < m.numVertices(); ++v)
    for (int c = 0; c < 3; ++c) L += double(G(v, c)) * ws.vertices(v, c);
  for (int j = 0; j < kJoints; ++j)
    for (int c = 0; c < 3; ++c) L += double(H(j, c)) * ws.joints(j, c);
  return L;
}

template <class Get>
double relErr(const BodyModel& m, BodyParams p, const Points& G, const JointMat& H, int n, Get get,
              const float* analytic, const ForwardOptions& o, float h) {
  BodyWorkspace ws = makeWorkspace(m);
  Eigen::VectorXd fd(n), an(n);
  for (int k = 0; k < n; ++k) {
    BodyParams pp = p, pm = p;
    get(pp)[k] += h;
    get(pm)[k] -= h;
    fd[k] = (loss(m, pp, G, H, ws, o) - loss(m, pm, G, H, ws, o)) / (2.0 * h);
    an[k] = analytic[k];
  }
  return (fd - an).norm() / std::max(1e-12, fd.norm());
}

void checkGradients(const BodyModel& m, const BodyParams& p, const ForwardOptions& o, bool withBeta) {
  std::mt19937 rng(99);
  std::normal_distribution<float> n(0, 1);
  Points G(m.numVertices(), 3);
  JointMat H;
  for (int i = 0; i < G.size(); ++i) G.data()[i] = n(rng);
  for (int i = 0; i < H.size(); ++i) H.data()[i] = n(rng);
  BodyWorkspace ws = makeWorkspace(m);
  bodyForward(m, p, ws, o);
  BodyGrad g;
  bodyBackward(m, p, ws, &G, &H, g, withBeta, o.denseWeights);
  // float model: a 1e-3 step for rotations and translation; hands and β enter (nearly) linearly
  // and have small gradients, so a larger step keeps rounding noise out of the difference.
  const float h = 1e-3f, hLinear = 1e-2f;
  double e;
  e = relErr(m, p, G, H, 3, [](BodyParams& q) { return q.t.data(); }, g.t.data(), o, h);
  BOOST_TEST(e < 1e-3, "t rel err " << e);
  e = relErr(m, p, G, H, 6, [](BodyParams& q) { return q.r.data(); }, g.r.data(), o, h);
  BOOST_TEST(e < 1e-3, "r rel err " << e);
  e = relErr(m, p, G, H, 6 * kBodyJoints, [](BodyParams& q) { return q.pose.data(); }, g.pose.data(), o, h);
  BOOST_TEST(e < 1e-3, "pose rel err " << e);
  e = relErr(m, p, G, H, 2 * kHandPca, [](BodyParams& q) { return q.hands.data(); }, g.hands.data(), o, hLinear);
  // the float finite difference is at the edge of its precision here: 0.9e-3 with SSE2, 1.05e-3
  // with FMA contraction (x86-64-v3), 1.2e-3 under clang -O1 (the sanitizer build)
  BOOST_TEST(e < 2e-3, "hands rel err " << e);
  if (withBeta) {
    e = relErr(m, p, G, H, kBetas, [](BodyParams& q) { return q.beta.data(); }, g.beta.data(), o, hLinear);
    BOOST_TEST(e < 1e-3, "beta rel err " << e);
  }
}

}  // namespace

BOOST_AUTO_TEST_CASE(mannequin_is_closed_oriented_single_component) {
  const BodyModel& m = mannequin();
  BOOST_TEST(m.numVertices() >= 3000);
  BOOST_TEST(m.numVertices() <= 12000);
  MeshTopology t = meshTopology(m.vTemplate, m.faces);
  BOOST_TEST(t.closed);
  BOOST_TEST(t.oriented);
  BOOST_TEST(t.components == 1);
  BOOST_TEST(t.boundaryEdges == 0);
  BOOST_TEST(t.nonManifoldEdges == 0);
  BOOST_TEST(t.volume > 0.04);  // outward winding; an adult is ~0.06 m³
  BOOST_TEST(t.volume < 0.09);
  // Euler characteristic of a sphere-like closed surface: V − E + F = 2 (no handles)
  const long E = 3L * m.faces.rows() / 2;
  BOOST_TEST(m.numVertices() - E + m.faces.rows() == 2);
}

BOOST_AUTO_TEST_CASE(mannequin_weights_sum_to_one_with_at_most_four_influences) {
  const BodyModel& m = mannequin();
  BOOST_TEST(m.skinWeights.cols() == kMaxInfluences);
  for (int v = 0; v < m.numVertices(); ++v) {
    BOOST_TEST(std::abs(m.skinWeights.row(v).sum() - 1.0f) < 1e-5f);
    BOOST_TEST(m.skinWeights.row(v).minCoeff() >= 0.0f);
  }
  // weights are smooth: neighbouring vertices never jump from one joint to an unrelated one
  Eigen::MatrixXf W = denseSkinWeights(m);
  double maxJump = 0;
  for (int f = 0; f < m.faces.rows(); ++f)
    for (int e = 0; e < 3; ++e)
      maxJump = std::max<double>(maxJump, (W.row(m.faces(f, e)) - W.row(m.faces(f, (e + 1) % 3))).cwiseAbs().maxCoeff());
  BOOST_TEST(maxJump < 0.6, "largest weight change across an edge " << maxJump);
}

BOOST_AUTO_TEST_CASE(mannequin_tree_and_rest_joints) {
  const BodyModel& m = mannequin();
  BOOST_TEST(std::string(kJointNames[0]) == "pelvis");
  BOOST_TEST(std::string(kJointNames[21]) == "right_wrist");
  BOOST_TEST(std::string(kJointNames[54]) == "right_thumb3");
  BOOST_TEST(kJointParents[20] == 18);
  BOOST_TEST(kJointParents[37] == 20);
  for (int j = 1; j < kJoints; ++j) BOOST_TEST(kJointParents[j] < j);
  JointMat J = m.jointRegressor * m.vTemplate;
  const auto& ref = mannequinReferenceJoints();
  for (int j = 0; j < kJoints; ++j) BOOST_TEST((J.row(j).transpose() - ref[j]).norm() < 0.01f, kJointNames[j]);
  // symmetrized reference skeleton (body-reference §6.1): pelvis 0.95 m, hip separation 0.122 m
  BOOST_TEST(std::abs(ref[0].y() - 0.95f) < 1e-6f);
  BOOST_TEST(std::abs((ref[1] - ref[2]).norm() - 0.122f) < 1e-3f);
  for (int j = 1; j < kJoints; ++j) {  // mirror symmetry of the skeleton
    const std::string n = kJointNames[j];
    if (n.rfind("left_", 0) != 0) continue;
    int r = -1;
    for (int k = 0; k < kJoints; ++k)
      if (std::string(kJointNames[k]) == "right_" + n.substr(5)) r = k;
    BOOST_REQUIRE(r >= 0);
    BOOST_TEST((ref[j] - Vec3(-ref[r].x(), ref[r].y(), ref[r].z())).norm() < 1e-6f, n);
  }
  BOOST_TEST(m.vTemplate.col(1).minCoeff() > -0.005f);  // feet on the floor
  BOOST_TEST(m.vTemplate.col(1).minCoeff() < 0.005f);
}

BOOST_AUTO_TEST_CASE(mannequin_stature_and_shape_components) {
  const BodyModel& m = mannequin();
  Beta b = Beta::Zero();
  const float s0 = stature(m, b);
  BOOST_TEST(s0 > 1.60f);
  BOOST_TEST(s0 < 1.80f);
  float prev = 0;
  for (float x = -3.0f; x <= 3.0f; x += 0.5f) {
    b[0] = x;
    const float s = stature(m, b);
    BOOST_TEST(s > prev, "stature not increasing at beta0 = " << x);
    prev = s;
  }
  b[0] = -3;
  BOOST_TEST(stature(m, b) <= 1.50f);
  b[0] = 3;
  BOOST_TEST(stature(m, b) >= 1.95f);
  // each component changes the body; the named ones change what they say
  BodyWorkspace ws = makeWorkspace(m);
  auto jointsAt = [&](int comp, float val) {
    Beta bb = Beta::Zero();
    bb[comp] = val;
    shapeBody(m, bb, ws);
    return JointMat(ws.restJoints);
  };
  for (int c = 0; c < kBetas; ++c) BOOST_TEST(m.shapeDirs.col(c).norm() > 1e-3f, "component " << c);
  auto volumeAt = [&](int comp, float val) {
    Beta bb = Beta::Zero();
    bb[comp] = val;
    shapeBody(m, bb, ws);
    return meshTopology(ws.vShaped, m.faces).volume;
  };
  BOOST_TEST(volumeAt(1, 2) > 1.1 * volumeAt(1, 0));                                          // girth
  BOOST_TEST(jointsAt(2, 2)(0, 1) > jointsAt(2, 0)(0, 1) + 0.05f);                             // leg length lifts the pelvis
  BOOST_TEST(jointsAt(3, 2)(16, 0) - jointsAt(3, 2)(17, 0) > jointsAt(3, 0)(16, 0) - jointsAt(3, 0)(17, 0) + 0.03f);  // shoulders
  BOOST_TEST(jointsAt(4, 2)(1, 0) - jointsAt(4, 2)(2, 0) > jointsAt(4, 0)(1, 0) - jointsAt(4, 0)(2, 0) + 0.01f);      // hips
  BOOST_TEST(jointsAt(6, 2)(20, 0) > jointsAt(6, 0)(20, 0) + 0.03f);                           // arm length
  // β moves joints continuously and linearly (blend shapes are linear)
  JointMat a = jointsAt(0, 1), c = jointsAt(0, 2), z = jointsAt(0, 0);
  BOOST_TEST(((c - z) - 2 * (a - z)).norm() < 1e-4f);
}

BOOST_AUTO_TEST_CASE(mannequin_contact_parts_and_front) {
  const BodyModel& m = mannequin();
  for (const char* name : {"left_foot_sole", "right_foot_sole", "gluteus", "back", "thighs", "left_hand", "right_hand"}) {
    BOOST_REQUIRE(m.contactParts.count(name));
    BOOST_TEST(m.contactParts.at(name).size() >= 20u, name);
  }
  for (int v : m.contactParts.at("left_foot_sole")) {
    BOOST_TEST(m.vTemplate(v, 1) < 0.035f);
    BOOST_TEST(m.vTemplate(v, 0) > 0.0f);
  }
  for (int v : m.contactParts.at("back")) BOOST_TEST(m.vTemplate(v, 2) < 0.0f);
  for (int v : m.contactParts.at("right_hand")) BOOST_TEST(m.vTemplate(v, 0) < -0.6f);
  // left/right symmetric within a few vertices' worth
  const double ls = double(m.contactParts.at("left_foot_sole").size()), rs = double(m.contactParts.at("right_foot_sole").size());
  BOOST_TEST(std::abs(ls - rs) / ls < 0.2);
  // the front is distinguishable: the face (nose) and toes stick out toward +Z
  float headFront = -1, headBack = 1;
  for (int v = 0; v < m.numVertices(); ++v)
    if (m.vTemplate(v, 1) > 1.55f) {
      headFront = std::max(headFront, m.vTemplate(v, 2));
      headBack = std::min(headBack, m.vTemplate(v, 2));
    }
  BOOST_TEST(headFront + headBack > 0.01f);
}

BOOST_AUTO_TEST_CASE(mannequin_is_deterministic) {
  const BodyModel a = buildMannequin(), b = buildMannequin();
  BOOST_TEST(a.numVertices() == b.numVertices());
  BOOST_TEST((a.vTemplate.array() == b.vTemplate.array()).all());
  BOOST_TEST((a.faces.array() == b.faces.array()).all());
  BOOST_TEST((a.skinWeights.array() == b.skinWeights.array()).all());
  BOOST_TEST((a.shapeDirs.array() == b.shapeDirs.array()).all());
  BOOST_TEST(a.jointRegressor.isApprox(b.jointRegressor, 0.0f));
}

BOOST_AUTO_TEST_CASE(rest_pose_and_rigid_motion) {
  const BodyModel& m = mannequin();
  BodyWorkspace ws = makeWorkspace(m);
  BodyParams p;
  p.hands.setZero();
  // hands at the relaxed mean curl the fingers; compare with the shaped body elsewhere
  bodyForward(m, p, ws);
  JointMat J = m.jointRegressor * m.vTemplate;
  for (int j = 0; j < kLeftHandFirst; ++j) BOOST_TEST((ws.joints.row(j) - J.row(j)).norm() < 1e-5f);
  // a global rotation + translation moves the body rigidly about the pelvis joint
  std::mt19937 rng(5);
  Points rest = ws.vertices;
  JointMat restJ = ws.joints;
  const Mat3 R = axisAngleToMatrix<float>(Vec3(0.3f, 1.1f, -0.4f));
  matrixToRot6d<float>(R, p.r.data());
  p.t = Vec3(1.0f, 0.2f, -2.0f);
  bodyForward(m, p, ws);
  const Vec3 j0 = J.row(0).transpose();
  for (int v = 0; v < m.numVertices(); v += 7) {
    const Vec3 expect = R * (rest.row(v).transpose() - j0) + j0 + p.t;
    BOOST_TEST((ws.vertices.row(v).transpose() - expect).norm() < 1e-5f);
  }
  for (int j = 0; j < kJoints; ++j)
    BOOST_TEST((ws.joints.row(j).transpose() - (R * (restJ.row(j).transpose() - j0) + j0 + p.t)).norm() < 1e-5f);
  // bone lengths are preserved by any pose
  BodyParams q = randomParams(rng);
  q.beta.setZero();
  bodyForward(m, q, ws);
  for (int j = 1; j < kJoints; ++j) {
    const float rl = (J.row(j) - J.row(kJointParents[j])).norm();
    const float pl = (ws.joints.row(j) - ws.joints.row(kJointParents[j])).norm();
    BOOST_TEST(std::abs(rl - pl) < 1e-5f);
  }
}

BOOST_AUTO_TEST_CASE(joints_only_matches_full_forward) {
  const BodyModel& m = mannequin();
  std::mt19937 rng(8);
  BodyParams p = randomParams(rng);
  BodyWorkspace a = makeWorkspace(m), b = makeWorkspace(m);
  bodyForward(m, p, a);
  ForwardOptions o;
  o.vertices = false;
  bodyForward(m, p, b, o);
  BOOST_TEST((a.joints - b.joints).norm() < 1e-6f);
}

BOOST_AUTO_TEST_CASE(dense_and_sparse_skinning_agree) {
  const BodyModel& m = mannequin();
  std::mt19937 rng(3);
  BodyParams p = randomParams(rng);
  Eigen::MatrixXf W = denseSkinWeights(m);
  BodyWorkspace a = makeWorkspace(m), b = makeWorkspace(m);
  bodyForward(m, p, a);
  ForwardOptions o;
  o.denseWeights = &W;
  bodyForward(m, p, b, o);
  BOOST_TEST((a.vertices - b.vertices).cwiseAbs().maxCoeff() < 1e-5f);
  Points G = Points::Random(m.numVertices(), 3);
  BodyGrad ga, gb;
  bodyBackward(m, p, a, &G, nullptr, ga, true);
  bodyBackward(m, p, b, &G, nullptr, gb, true, &W);
  BOOST_TEST((ga.pose - gb.pose).norm() <= 1e-3f * ga.pose.norm());
  BOOST_TEST((ga.beta - gb.beta).norm() <= 1e-3f * ga.beta.norm());
}

BOOST_AUTO_TEST_CASE(gradients_match_finite_differences) {
  std::mt19937 rng(11);
  checkGradients(mannequin(), randomParams(rng), ForwardOptions{}, true);
}

BOOST_AUTO_TEST_CASE(gradients_match_finite_differences_dense_path) {
  std::mt19937 rng(12);
  Eigen::MatrixXf W = denseSkinWeights(mannequin());
  ForwardOptions o;
  o.denseWeights = &W;
  checkGradients(mannequin(), randomParams(rng), o, false);
}

BOOST_AUTO_TEST_CASE(gradients_match_finite_differences_with_pose_correctives) {
  // SMPL-X bodies carry pose correctives; give the mannequin a random corrective basis to test them
  BodyModel m = mannequin();
  std::mt19937 rng(13);
  std::normal_distribution<float> n(0, 0.002f);
  m.poseDirs.resize(3 * m.numVertices(), kPoseFeatures);
  for (int i = 0; i < m.poseDirs.size(); ++i) m.poseDirs.data()[i] = n(rng);
  BodyParams p = randomParams(rng);
  BodyWorkspace ws = makeWorkspace(m), plain = makeWorkspace(m);
  bodyForward(m, p, ws);
  ForwardOptions off;
  off.correctives = false;
  bodyForward(m, p, plain, off);
  BOOST_TEST((ws.vertices - plain.vertices).norm() > 1e-3f);  // correctives do act
  checkGradients(m, p, ForwardOptions{}, true);
}

BOOST_AUTO_TEST_CASE(hand_pose_moves_only_fingers) {
  const BodyModel& m = mannequin();
  BodyWorkspace a = makeWorkspace(m), b = makeWorkspace(m);
  BodyParams p;
  bodyForward(m, p, a);
  p.hands[0] = 2.0f;  // left index curl
  bodyForward(m, p, b);
  for (int j = 0; j < kLeftHandFirst; ++j) BOOST_TEST((a.joints.row(j) - b.joints.row(j)).norm() < 1e-6f);
  BOOST_TEST((a.joints.row(27) - b.joints.row(27)).norm() > 0.005f);  // left_index3 moved
  BOOST_TEST((a.joints.row(42) - b.joints.row(42)).norm() < 1e-6f);   // right hand untouched
  // curling moves the fingertip toward the palm side (−y in the T-pose)
  BOOST_TEST(b.joints(27, 1) < a.joints(27, 1));
  p.hands.setZero();
  p.hands[kHandPca + 0] = 2.0f;  // right index: mirror image
  bodyForward(m, p, b);
  BOOST_TEST(b.joints(42, 1) < a.joints(42, 1));
}

BOOST_AUTO_TEST_CASE(validate_rejects_broken_models) {
  BodyModel m = mannequin();
  m.skinWeights(0, 0) += 0.5f;
  BOOST_CHECK_THROW(validateBodyModel(m, "broken"), Error);
  m = mannequin();
  m.faces(0, 0) = m.numVertices();
  BOOST_CHECK_THROW(validateBodyModel(m, "broken"), Error);
  m = mannequin();
  m.vTemplate(3, 1) = std::nanf("");
  try {
    validateBodyModel(m, "broken.npz");
    BOOST_FAIL("no error");
  } catch (const Error& e) {
    BOOST_TEST(std::string(e.what()).find("broken.npz") == 0);
  }
}
