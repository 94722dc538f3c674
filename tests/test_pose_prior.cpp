// PosePrior: save/load, decoder gradients, and the committed weights on held-out test subjects.
#define BOOST_TEST_MODULE pose_prior
#include <boost/test/unit_test.hpp>
#include <cstdlib>
#include <filesystem>

#include "longmotion/mannequin.h"
#include "longmotion/mocap_corpus.h"
#include "longmotion/nn/ops.h"
#include "longmotion/pose_prior.h"
#include "longmotion/retarget.h"
#include "longmotion/rotations.h"

using namespace lm;
using PoseVec = Eigen::Matrix<float, kPoseDim, 1>;
using Latent = Eigen::Matrix<float, kPoseLatent, 1>;

namespace {
std::string dataDir() {
  const char* e = std::getenv("LONGMOTION_DATA");
  return e ? e : std::string(LM_SOURCE_DIR) + "/../shared/data";
}
std::string weights() { return std::string(LM_SOURCE_DIR) + "/models/pose_prior.safetensors"; }
}  // namespace

BOOST_AUTO_TEST_CASE(flexion_convention) {
  PoseVec rest = BodyParams::identityPose();
  BOOST_TEST(limbFlexionDeg(rest).cwiseAbs().maxCoeff() < 1e-4);
  PoseVec p = rest;
  matrixToRot6d<float>(axisAngleToMatrix<float>(Vec3(0.5f, 0, 0)), p.data() + 6 * (4 - 1));  // left knee bends back
  BOOST_TEST(std::abs(limbFlexionDeg(p)[0] - 0.5 * 180 / M_PI) < 1e-3);
  matrixToRot6d<float>(axisAngleToMatrix<float>(Vec3(0, -0.4f, 0)), p.data() + 6 * (18 - 1));  // left forearm forward
  BOOST_TEST(std::abs(limbFlexionDeg(p)[2] - 0.4 * 180 / M_PI) < 1e-3);
  matrixToRot6d<float>(axisAngleToMatrix<float>(Vec3(0, 0.4f, 0)), p.data() + 6 * (19 - 1));  // right: mirror image
  BOOST_TEST(std::abs(limbFlexionDeg(p)[3] - 0.4 * 180 / M_PI) < 1e-3);
}

BOOST_AUTO_TEST_CASE(save_load_round_trip_and_valid_rotations) {
  PosePrior a(7), b(8);
  Latent z;
  for (int i = 0; i < kPoseLatent; ++i) z[i] = 0.1f * float(i % 7) - 0.3f;
  const std::string path = std::string(LM_BINARY_DIR) + "/pose_prior_roundtrip.safetensors";
  a.save(path, false);
  BOOST_TEST((a.decodePose(z) - b.decodePose(z)).norm() > 1e-3f);
  b.load(path);
  BOOST_TEST((a.decodePose(z) - b.decodePose(z)).norm() < 1e-6f);
  // decoded 6D is clean: decoding its own Gram-Schmidt rotation gives it back
  PoseVec p = a.decodePose(z);
  for (int j = 0; j < kBodyJoints; ++j) {
    Mat3 R = rot6dToMatrix(p.data() + 6 * j);
    BOOST_TEST(std::abs(R.determinant() - 1.0f) < 1e-5f);
    float x[6];
    matrixToRot6d<float>(R, x);
    for (int k = 0; k < 6; ++k) BOOST_TEST(std::abs(x[k] - p[6 * j + k]) < 1e-6f);
  }
  BOOST_CHECK_THROW(b.load("/nonexistent/prior.safetensors"), Error);
}

BOOST_AUTO_TEST_CASE(decoder_gradient_matches_finite_differences) {
  // the motion optimizer differentiates through the decoder: L = <G, decode(z)>
  PosePrior pp(3);
  nn::Rng rng(5);
  nn::Tensor z(nn::Shape{1, kPoseLatent}), G(nn::Shape{1, kPoseDim});
  rng.fillNormal(z);
  rng.fillNormal(G);
  nn::Tape t;
  nn::Var vz = t.input(z);
  nn::Var loss = nn::sum(nn::mul(pp.decode(t, vz), t.constant(G)));
  t.backward(loss);
  const nn::Tensor g = t.grad(vz);
  auto L = [&](const nn::Tensor& zz) {
    nn::Tape u;
    return double(nn::sum(nn::mul(pp.decode(u, u.constant(zz)), u.constant(G))).value().item());
  };
  double num = 0, den = 0;
  for (int i = 0; i < kPoseLatent; ++i) {
    nn::Tensor zp = z, zm = z;
    zp.ptr()[i] += 1e-3f;
    zm.ptr()[i] -= 1e-3f;
    const double fd = (L(zp) - L(zm)) / 2e-3;
    num += (fd - g.ptr()[i]) * (fd - g.ptr()[i]);
    den += fd * fd;
  }
  BOOST_TEST(std::sqrt(num / den) < 1e-2);  // piecewise-linear (LeakyReLU) net: FD exact between kinks
}

BOOST_AUTO_TEST_CASE(frozen_decoder_equals_decode_and_leaves_the_weights_without_gradient) {
  PosePrior pp(3);
  nn::Rng rng(7);
  nn::Tensor z(nn::Shape{4, kPoseLatent}), G(nn::Shape{4, kPoseDim});
  rng.fillNormal(z);
  rng.fillNormal(G);
  nn::Tape a, b;
  nn::Var za = a.input(z), zb = b.input(z);
  nn::Var ya = pp.decode(a, za), yb = pp.decodeFrozen(b, zb);
  BOOST_TEST((ya.value().data.array() == yb.value().data.array()).all());
  pp.params().zeroGrad();
  b.backward(nn::sum(nn::mul(yb, b.constant(G))));
  for (const nn::Parameter* q : pp.params().all()) BOOST_TEST(q->grad.data.cwiseAbs().maxCoeff() == 0.f, q->name);
  a.backward(nn::sum(nn::mul(ya, a.constant(G))));
  BOOST_TEST((a.grad(za).data - b.grad(zb).data).cwiseAbs().maxCoeff() < 1e-6f);
}

BOOST_AUTO_TEST_CASE(committed_weights_reconstruct_test_subjects) {
  BOOST_REQUIRE_MESSAGE(std::filesystem::exists(weights()), "missing " << weights());
  PosePrior pp;
  pp.load(weights());
  const BodyModel body = buildMannequin();
  std::map<int, double> sum;
  std::map<int, int> n;
  std::map<std::string, double> clipDeg;
  double sitSum = 0;
  int sitN = 0;
  int clips = 0;
  for (const auto& c : listMocap(dataDir())) {
    if (c.split != Split::Test) continue;
    const Motion m = retargetBvh(loadBvh(c.path), body, RetargetOptions{}, nullptr, c.path);
    double cs = 0;
    int cn = 0;
    for (size_t f = 0; f < m.frames.size(); f += 4, ++cn) {
      const PoseVec& x = m.frames[f].pose;
      cs += meanJointAngle(x, pp.decodePose(pp.encodeMean(x)));
    }
    // sit clips of the test subjects: seated postures the prior's training data holds little of
    if (c.category == "sit") {
      sitSum += cs, sitN += cn;
      clipDeg[c.file] = cs / cn * 180.0 / M_PI;
      ++clips;
      continue;
    }
    sum[c.subject] += cs, n[c.subject] += cn;
    clipDeg[c.file] = cs / cn * 180.0 / M_PI;
    ++clips;
  }
  BOOST_REQUIRE(clips >= 5);
  double all = 0, walks = 0;
  int nAll = 0, nWalks = 0;
  for (auto& [s, v] : sum) {
    BOOST_TEST_MESSAGE("test subject " << s << ": " << n[s] << " poses, mean per-joint error " << v / n[s] * 180.0 / M_PI << " deg");
    all += v, nAll += n[s];
    if (s == 7 || s == 13) walks += v, nWalks += n[s];
  }
  for (auto& [f, d] : clipDeg) BOOST_TEST_MESSAGE("  " << f << ": " << d << " deg");
  const double deg = all / nAll * 180.0 / M_PI, degWalks = walks / nWalks * 180.0 / M_PI;
  BOOST_TEST_MESSAGE("test subjects: " << clips << " clips, " << nAll << " poses, mean per-joint error " << deg << " deg; subjects 7, 13: "
                                       << degWalks << " deg");
  // Bounds: the walks and jumps of test subjects 7 and 13 within 6 deg (5.05 with the committed
  // encoder); with the exercise clips of 13 and 14 (stretches, squats, twists no training subject
  // shows) within 6.5 deg (6.06); their sit clips (stools, a stepstool) within 8.5 deg (about 7.3:
  // the prior was trained with one seated subject).
  BOOST_TEST(degWalks <= 6.0);
  BOOST_TEST(deg <= 6.5);
  if (sitN > 0) {
    const double sitDeg = sitSum / sitN * 180.0 / M_PI;
    BOOST_TEST_MESSAGE("test sit clips: " << sitN << " poses, " << sitDeg << " deg");
    BOOST_TEST(sitDeg <= 8.5);
  }
}

BOOST_AUTO_TEST_CASE(committed_weights_sample_plausible_poses) {
  BOOST_REQUIRE(std::filesystem::exists(weights()));
  PosePrior pp;
  pp.load(weights());
  nn::Rng rng(2024);
  int bad = 0;
  const int N = 1000;
  for (int i = 0; i < N; ++i) {
    Latent z;
    for (int k = 0; k < kPoseLatent; ++k) z[k] = rng.normal();
    if (limbFlexionDeg(pp.decodePose(z)).minCoeff() < -10.0) ++bad;
  }
  BOOST_TEST_MESSAGE(bad << " of " << N << " sampled poses hyperextend a knee or elbow by more than 10 deg");
  BOOST_TEST(bad <= N / 20);
}
