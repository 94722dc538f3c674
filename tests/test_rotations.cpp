// Rotation conversions: round trips, near-0 and near-π stability, derivatives vs finite differences.
#define BOOST_TEST_MODULE rotations
#include <boost/test/unit_test.hpp>
#include <random>

#include "longmotion/rotations.h"

using namespace lm;
using Md = M3<double>;
using Vd = V3<double>;

namespace {
std::mt19937 rng(1234);
Vd randomAxis() {
  std::normal_distribution<double> n(0, 1);
  Vd v(n(rng), n(rng), n(rng));
  return v.normalized();
}
Md randomRotation() {
  std::uniform_real_distribution<double> u(0, M_PI);
  return axisAngleToMatrix<double>(randomAxis() * u(rng));
}
double rotDist(const Md& A, const Md& B) { return (A - B).cwiseAbs().maxCoeff(); }
}  // namespace

BOOST_AUTO_TEST_CASE(rot6d_layout_is_first_two_columns_row_by_row) {
  Md R = randomRotation();
  double x[6];
  matrixToRot6d<double>(R, x);
  BOOST_TEST(x[0] == R(0, 0));
  BOOST_TEST(x[1] == R(0, 1));
  BOOST_TEST(x[2] == R(1, 0));
  BOOST_TEST(x[3] == R(1, 1));
  BOOST_TEST(x[4] == R(2, 0));
  BOOST_TEST(x[5] == R(2, 1));
}

BOOST_AUTO_TEST_CASE(rot6d_round_trip_and_gram_schmidt) {
  for (int i = 0; i < 200; ++i) {
    Md R = randomRotation();
    double x[6];
    matrixToRot6d<double>(R, x);
    BOOST_TEST(rotDist(rot6dToMatrix(x), R) < 1e-12);
    // scaled and skewed inputs still decode to a proper rotation with column 0 ∥ a
    std::normal_distribution<double> n(0, 0.3);
    for (double& v : x) v = v * 2.5 + n(rng);
    Md Q = rot6dToMatrix(x);
    BOOST_TEST((Q.transpose() * Q - Md::Identity()).norm() < 1e-12);
    BOOST_TEST(std::abs(Q.determinant() - 1.0) < 1e-12);
    Vd a(x[0], x[2], x[4]);
    BOOST_TEST((Q.col(0) - a.normalized()).norm() < 1e-12);
  }
  double degenerate[6] = {0, 0, 0, 0, 0, 0};
  Md Q = rot6dToMatrix(degenerate);
  BOOST_TEST(std::abs(Q.determinant() - 1.0) < 1e-12);
  double parallel[6] = {1, 2, 0, 0, 0, 0};  // b ∥ a
  Q = rot6dToMatrix(parallel);
  BOOST_TEST((Q.transpose() * Q - Md::Identity()).norm() < 1e-12);
}

BOOST_AUTO_TEST_CASE(rot6d_backward_matches_finite_differences) {
  std::normal_distribution<double> n(0, 1);
  for (int trial = 0; trial < 50; ++trial) {
    double x[6];
    for (double& v : x) v = n(rng);
    Md G;  // L = <G, R(x)>
    for (int i = 0; i < 9; ++i) G(i / 3, i % 3) = n(rng);
    double g[6] = {0, 0, 0, 0, 0, 0};
    rot6dToMatrixBackward<double>(x, G, g);
    for (int k = 0; k < 6; ++k) {
      const double h = 1e-6;
      double xp[6], xm[6];
      std::copy(x, x + 6, xp);
      std::copy(x, x + 6, xm);
      xp[k] += h;
      xm[k] -= h;
      const double fd = ((G.array() * rot6dToMatrix(xp).array()).sum() - (G.array() * rot6dToMatrix(xm).array()).sum()) / (2 * h);
      BOOST_TEST(std::abs(fd - g[k]) <= 1e-3 * std::max(1.0, std::abs(fd)), "k=" << k << " fd=" << fd << " an=" << g[k]);
    }
  }
}

BOOST_AUTO_TEST_CASE(axis_angle_round_trip_including_near_zero_and_near_pi) {
  std::vector<double> angles = {0.0, 1e-12, 1e-8, 1e-4, 0.1, 1.0, 2.0, 3.0, M_PI - 1e-3, M_PI - 1e-6, M_PI - 1e-9, M_PI};
  for (double a : angles)
    for (int i = 0; i < 20; ++i) {
      Vd axis = randomAxis();
      Vd w = axis * a;
      Md R = axisAngleToMatrix(w);
      BOOST_TEST((R.transpose() * R - Md::Identity()).norm() < 1e-12);
      Vd w2 = matrixToAxisAngle(R);
      // the rotation must be the same; near π the axis sign may flip (w and −w are equal at π)
      BOOST_TEST(rotDist(axisAngleToMatrix(w2), R) < 1e-9, "angle " << a);
      if (a < M_PI - 1e-3) BOOST_TEST((w2 - w).norm() < 1e-9 + 1e-9 * a, "angle " << a);
      BOOST_TEST(std::abs(w2.norm() - a) < 1e-8, "angle " << a << " got " << w2.norm());
    }
  // exact identities
  BOOST_TEST(matrixToAxisAngle<double>(Md::Identity()).norm() == 0.0);
  Md Rz = Md::Identity();
  Rz(0, 0) = Rz(1, 1) = -1;  // 180° about z
  Vd wz = matrixToAxisAngle(Rz);
  BOOST_TEST(std::abs(std::abs(wz.z()) - M_PI) < 1e-12);
  BOOST_TEST(std::abs(wz.x()) + std::abs(wz.y()) < 1e-12);
}

BOOST_AUTO_TEST_CASE(axis_angle_matches_rodrigues_and_eigen) {
  for (int i = 0; i < 50; ++i) {
    Vd axis = randomAxis();
    double a = 3.0 * (i + 1) / 50.0;
    Md R = axisAngleToMatrix<double>(axis * a);
    Md E = Eigen::AngleAxisd(a, axis).toRotationMatrix();
    BOOST_TEST(rotDist(R, E) < 1e-12);
  }
}

BOOST_AUTO_TEST_CASE(axis_angle_backward_matches_finite_differences) {
  std::normal_distribution<double> n(0, 1);
  std::vector<double> scales = {0.0, 1e-5, 0.01, 0.5, 1.5, 3.0};
  for (double s : scales)
    for (int trial = 0; trial < 10; ++trial) {
      Vd w = randomAxis() * s;
      Md G;
      for (int i = 0; i < 9; ++i) G(i / 3, i % 3) = n(rng);
      Vd g = axisAngleToMatrixBackward(w, G);
      for (int k = 0; k < 3; ++k) {
        const double h = 1e-6;
        Vd wp = w, wm = w;
        wp[k] += h;
        wm[k] -= h;
        const double fd = ((G.array() * axisAngleToMatrix(wp).array()).sum() - (G.array() * axisAngleToMatrix(wm).array()).sum()) / (2 * h);
        BOOST_TEST(std::abs(fd - g[k]) <= 1e-6 * std::max(1.0, std::abs(fd)), "scale " << s << " k " << k);
      }
    }
}

BOOST_AUTO_TEST_CASE(quaternion_round_trips) {
  for (int i = 0; i < 200; ++i) {
    Md R = randomRotation();
    Eigen::Quaterniond q = matrixToQuaternion(R);
    BOOST_TEST(std::abs(q.norm() - 1.0) < 1e-12);
    BOOST_TEST(q.w() >= 0.0);
    BOOST_TEST(rotDist(q.toRotationMatrix(), R) < 1e-12);
    Vd w = quaternionToAxisAngle(q);
    BOOST_TEST(rotDist(axisAngleToMatrix(w), R) < 1e-10);
    Eigen::Quaterniond q2 = axisAngleToQuaternion(w);
    BOOST_TEST(std::abs(std::abs(q2.dot(q)) - 1.0) < 1e-10);
  }
  // near π every diagonal pivot branch of Shepperd's method is exercised
  for (int axis = 0; axis < 3; ++axis) {
    Vd e = Vd::Zero();
    e[axis] = 1;
    Md R = axisAngleToMatrix<double>(e * (M_PI - 1e-7));
    BOOST_TEST(rotDist(matrixToQuaternion(R).toRotationMatrix(), R) < 1e-12);
  }
}

BOOST_AUTO_TEST_CASE(slerp_properties) {
  for (int i = 0; i < 100; ++i) {
    Eigen::Quaterniond a = matrixToQuaternion(randomRotation()), b = matrixToQuaternion(randomRotation());
    BOOST_TEST(std::abs(std::abs(slerp(a, b, 0.0).dot(a)) - 1) < 1e-12);
    BOOST_TEST(std::abs(std::abs(slerp(a, b, 1.0).dot(b)) - 1) < 1e-12);
    // constant angular velocity: the angle to a grows linearly in u, along the shorter arc
    const double total = a.angularDistance(b);
    BOOST_TEST(total <= M_PI + 1e-12);
    for (double u : {0.25, 0.5, 0.75}) {
      Eigen::Quaterniond q = slerp(a, b, u);
      BOOST_TEST(std::abs(q.norm() - 1.0) < 1e-12);
      BOOST_TEST(std::abs(a.angularDistance(q) - u * total) < 1e-9);
    }
    // −b is the same rotation: same result
    Eigen::Quaterniond nb(-b.w(), -b.x(), -b.y(), -b.z());
    BOOST_TEST(std::abs(std::abs(slerp(a, nb, 0.3).dot(slerp(a, b, 0.3))) - 1) < 1e-12);
  }
  Eigen::Quaterniond a = matrixToQuaternion(randomRotation());
  Eigen::Quaterniond q = slerp(a, a, 0.5);  // nearly-equal inputs use the lerp fallback
  BOOST_TEST(std::abs(q.dot(a) - 1) < 1e-12);
}

BOOST_AUTO_TEST_CASE(heading_convention) {
  // heading 0 faces +Z, 90° faces +X (design §3)
  BOOST_TEST(std::abs(headingOf<double>(Md::Identity())) < 1e-12);
  BOOST_TEST(std::abs(headingOf<double>(rotationY<double>(M_PI / 2)) - M_PI / 2) < 1e-12);
  Vd f = rotationY<double>(M_PI / 2) * Vd(0, 0, 1);
  BOOST_TEST((f - Vd(1, 0, 0)).norm() < 1e-12);
}
