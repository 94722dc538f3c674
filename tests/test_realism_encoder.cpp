// Realism encoder and Fréchet distance: the distance against closed forms, window canonicalization
// invariances, the committed encoder's determinism, and its distances on captured clips.
#define BOOST_TEST_MODULE realism_encoder
#include <boost/test/unit_test.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <Eigen/QR>
#include <cmath>
#include <cstdlib>

#include "committed_models.h"
#include "longmotion/nn/tensor.h"
#include "longmotion/realism_encoder.h"

using namespace lm;

namespace {

std::string dataDir() {
  const char* e = std::getenv("LONGMOTION_DATA");
  return e ? e : std::string(LM_SOURCE_DIR) + "/../shared/data";
}
constexpr int kTrainClips = 12, kTestClips = 8;  // first clips of each split (seconds to retarget)
std::string encoderPath() { return std::string(LM_SOURCE_DIR) + "/models/realism_encoder.safetensors"; }

const RealismEncoder& committedEncoder() {
  static const RealismEncoder* e = [] {
    auto* q = new RealismEncoder();
    q->load(encoderPath());
    return q;
  }();
  return *e;
}

// n samples of d dims whose sample mean is exactly 0 and sample covariance (N − 1) exactly I.
Eigen::MatrixXd whitened(int n, int d, uint64_t seed) {
  nn::Rng rng(seed);
  Eigen::MatrixXd X(n, d);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < d; ++j) X(i, j) = rng.normal();
  X.rowwise() -= X.colwise().mean();
  const Eigen::MatrixXd C = X.transpose() * X / double(n - 1);
  const Eigen::MatrixXd L = Eigen::LLT<Eigen::MatrixXd>(C).matrixL();
  return X * L.transpose().inverse();
}

// A walking-like joint sequence: 22 joints around a pelvis moving along a curve, turning, at fps.
std::vector<Points> syntheticMotion(int frames, float fps) {
  std::vector<Points> seq;
  for (int f = 0; f < frames; ++f) {
    const float t = float(f) / fps;
    const float heading = 0.3f * t;  // turning left
    const Vec3 pelvis(std::sin(heading) * 1.2f * t, 0.9f + 0.02f * std::sin(6.0f * t), std::cos(heading) * 1.2f * t);
    Points p(55, 3);
    for (int j = 0; j < 55; ++j) {
      // body-frame offsets: x to the left, z forward, varied per joint and swinging in time
      const float side = (j % 2 == 1 ? 1.0f : -1.0f) * 0.1f * float(1 + j % 3);
      const Vec3 local(side, 0.05f * float(j % 7) - 0.9f * float(j % 5 == 4), 0.1f * std::sin(4.0f * t + float(j)));
      const Vec3 world(std::cos(heading) * local.x() + std::sin(heading) * local.z(), local.y(),
                       -std::sin(heading) * local.x() + std::cos(heading) * local.z());
      p.row(j) = (j == 0 ? pelvis : Vec3(pelvis + world)).transpose();
    }
    seq.push_back(p);
  }
  return seq;
}

std::vector<Points> transformed(const std::vector<Points>& seq, float angle, const Vec3& shift) {
  const Mat3 R = Eigen::AngleAxisf(angle, Vec3::UnitY()).toRotationMatrix();
  std::vector<Points> out;
  for (const auto& p : seq) {
    Points q = p;
    for (int j = 0; j < q.rows(); ++j) q.row(j) = (R * p.row(j).transpose() + shift).transpose();
    out.push_back(q);
  }
  return out;
}

double maxWindowDiff(const std::vector<RealismWindow>& a, const std::vector<RealismWindow>& b) {
  BOOST_REQUIRE_EQUAL(a.size(), b.size());
  double m = 0;
  for (size_t i = 0; i < a.size(); ++i) m = std::max(m, double((a[i].joints - b[i].joints).cwiseAbs().maxCoeff()));
  return m;
}

}  // namespace

BOOST_AUTO_TEST_CASE(frechet_of_a_set_with_itself_is_zero) {
  nn::Rng rng(3);
  Eigen::MatrixXd X(300, 16);
  for (int i = 0; i < X.rows(); ++i)
    for (int j = 0; j < X.cols(); ++j) X(i, j) = rng.normal() * (1 + j % 4) + 0.5 * j;
  BOOST_TEST(frechetDistance(X, X) < 1e-9);
  // fewer samples than dimensions: singular covariances are fine
  BOOST_TEST(frechetDistance(X.topRows(5), X.topRows(5)) < 1e-9);
}

BOOST_AUTO_TEST_CASE(frechet_of_gaussians_matches_the_closed_form_and_is_symmetric) {
  const int d = 12;
  Eigen::VectorXd sa(d), sb(d);
  Eigen::RowVectorXd ma(d), mb(d);
  for (int j = 0; j < d; ++j) sa[j] = 0.5 + 0.1 * j, sb[j] = 1.5 - 0.07 * j, ma[j] = 0.2 * j, mb[j] = -0.1 * j + 1;
  const Eigen::MatrixXd A = (whitened(500, d, 1) * sa.asDiagonal()).rowwise() + ma;
  const Eigen::MatrixXd B = (whitened(700, d, 2) * sb.asDiagonal()).rowwise() + mb;
  const double closed = (ma - mb).squaredNorm() + (sa - sb).squaredNorm();
  const double fab = frechetDistance(A, B), fba = frechetDistance(B, A);
  BOOST_TEST(std::abs(fab - closed) < 1e-8 * closed);
  BOOST_TEST(std::abs(fab - fba) < 1e-9 * closed);
  // a full covariance: turning both sets by the same rotation changes nothing
  const Eigen::MatrixXd Q = Eigen::HouseholderQR<Eigen::MatrixXd>(whitened(d + 5, d, 9).topRows(d)).householderQ();
  BOOST_TEST(std::abs(frechetDistance(A * Q, B * Q) - closed) < 1e-8 * closed);
}

BOOST_AUTO_TEST_CASE(frechet_rejects_bad_input) {
  const Eigen::MatrixXd a = Eigen::MatrixXd::Random(10, 4);
  BOOST_CHECK_THROW(frechetDistance(a.topRows(1), a), Error);
  BOOST_CHECK_THROW(frechetDistance(a, a.leftCols(3)), Error);
  Eigen::MatrixXd n = a;
  n(3, 2) = std::nan("");
  BOOST_CHECK_THROW(frechetDistance(a, n), Error);
}

BOOST_AUTO_TEST_CASE(windows_are_canonical_and_invariant_to_floor_moves) {
  const auto seq = syntheticMotion(150, 30.0f);
  const auto w = realismWindows(seq, 30.0f, 0.0f, 10);
  BOOST_TEST(w.size() == size_t((150 - 60) / 10 + 1));
  for (const auto& x : w) {
    // first frame: pelvis floor point at the origin, height kept, hip axis along +X (facing +Z)
    BOOST_TEST(std::abs(x.joints(0, 0)) < 1e-5f);
    BOOST_TEST(std::abs(x.joints(0, 2)) < 1e-5f);
    BOOST_TEST(std::abs(x.joints(0, 1) - 0.9f) < 0.03f);
    BOOST_TEST(x.joints(0, 3) - x.joints(0, 6) > 0.1f);
    BOOST_TEST(std::abs(x.joints(0, 5) - x.joints(0, 8)) < 1e-5f);
  }
  // a turn about +Y and a move on the floor; a vertical move with the floor moved alike
  for (float angle : {0.7f, -2.5f, 3.1f}) {
    const auto moved = transformed(seq, angle, Vec3(3.0f, 0.25f, -7.5f));
    const auto wm = realismWindows(moved, 30.0f, 0.25f, 10);
    BOOST_TEST(maxWindowDiff(w, wm) < 1e-4);
    const Eigen::MatrixXd fa = committedEncoder().encode(w), fb = committedEncoder().encode(wm);
    BOOST_TEST((fa - fb).cwiseAbs().maxCoeff() < 1e-4);
  }
  // 60 fps input is resampled to 30 fps (every other frame here, exactly)
  const auto seq60 = syntheticMotion(299, 60.0f);
  BOOST_TEST(maxWindowDiff(w, realismWindows(seq60, 60.0f, 0.0f, 10)) < 1e-5);
  // shorter than a window: none; bad input: one-line errors
  BOOST_TEST(realismWindows(std::vector<Points>(seq.begin(), seq.begin() + 59), 30.0f).empty());
  BOOST_CHECK_THROW(realismWindows(seq, 0.0f), Error);
  BOOST_CHECK_THROW(realismWindows(seq, 30.0f, 0.0f, 0), Error);
  std::vector<Points> few = seq;
  few[5] = Points::Zero(21, 3);
  BOOST_CHECK_THROW(realismWindows(few, 30.0f), Error);
  std::vector<Points> nan = seq;
  nan[7](3, 1) = std::nanf("");
  BOOST_CHECK_THROW(realismWindows(nan, 30.0f), Error);
}

BOOST_AUTO_TEST_CASE(committed_encoder_loads_and_encodes_deterministically) {
  const auto w = realismWindows(syntheticMotion(120, 30.0f), 30.0f, 0.0f, 5);
  const Eigen::MatrixXd a = committedEncoder().encode(w);
  RealismEncoder other;
  other.load(encoderPath());
  const Eigen::MatrixXd b = other.encode(w);
  BOOST_TEST(a.rows() == Eigen::Index(w.size()));
  BOOST_TEST(a.cols() == kRealismFeatureDim);
  BOOST_TEST(a.allFinite());
  BOOST_TEST((a - b).cwiseAbs().maxCoeff() == 0.0);
  BOOST_TEST((a - committedEncoder().encode(w)).cwiseAbs().maxCoeff() == 0.0);
  BOOST_TEST(committedEncoder().encode({}).rows() == 0);
  RealismEncoder fresh;  // random weights differ
  BOOST_TEST((fresh.encode(w) - a).cwiseAbs().maxCoeff() > 1e-3);
  // another network's file is refused with its name
  BOOST_CHECK_THROW(fresh.load(std::string(LM_SOURCE_DIR) + "/models/pose_prior.safetensors"), Error);
}

BOOST_AUTO_TEST_CASE(captured_test_scores_near_zero_against_itself_and_a_foot_sliding_copy_worse_than_the_floor) {
  // the first clips of each split keep this to seconds; the full numbers: `longmotion eval fid`
  const auto& body = testing_models::mannequin();
  const auto train = capturedJoints(dataDir(), Split::Train, body, false, kTrainClips);
  const auto test = capturedJoints(dataDir(), Split::Test, body, false, kTestClips);
  const RealismReference r = realismReference(committedEncoder(), train, test);
  BOOST_TEST_MESSAGE("train " << r.trainWindows << " / test " << r.testWindows << " windows: floor " << r.trainVsTest << ", halves "
                              << r.testHalves << ", self " << r.testVsSelf << ", foot slide " << r.footSlide << ", jitter " << r.jitter);
  BOOST_TEST(r.testVsSelf < 1e-6);
  BOOST_TEST(r.footSlide > 2.0 * r.trainVsTest);
  BOOST_TEST(r.jitter > 2.0 * r.trainVsTest);
  // a gentler slide still scores above the self distance by a wide margin, a stronger one higher
  RealismCorruptionParams gentle, strong;
  gentle.slideAmplitudeM = 0.04f, strong.slideAmplitudeM = 0.15f;
  const double fg = realismReference(committedEncoder(), train, test, kRealismDefaultStride, gentle).footSlide;
  const double fs = realismReference(committedEncoder(), train, test, kRealismDefaultStride, strong).footSlide;
  BOOST_TEST_MESSAGE("foot slide 0.25 m/s " << fg << ", 0.94 m/s " << fs);
  BOOST_TEST(fg < r.footSlide);
  BOOST_TEST(fs > r.footSlide);
}
