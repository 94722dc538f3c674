// longmotion — every rotation conversion in one place.
//
// 6D layout (VPoser / PSI / Wang et al.): the first two COLUMNS of R, flattened row by row:
//   x = (R00, R01, R10, R11, R20, R21);  a = (x0, x2, x4) is column 0, b = (x1, x3, x5) column 1.
// Decoding is Gram-Schmidt: c0 = a/|a|, c1 = normalize(b - (c0·b) c0), c2 = c0 × c1.
// Axis-angle ω: R = exp([ω]×), angle |ω|, stable at 0 (series) and at π (via quaternions).
// Quaternions are Eigen::Quaternion (w, x, y, z), unit, R = q.toRotationMatrix().
// Everything is templated on the scalar so tests can run in double; the core uses float.
#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>
#include "longmotion/portable_math.h"
#include <cmath>

namespace lm {

template <class S> using M3 = Eigen::Matrix<S, 3, 3>;
template <class S> using V3 = Eigen::Matrix<S, 3, 1>;
template <class S> using V6 = Eigen::Matrix<S, 6, 1>;

// ------------------------------------------------------------------ 6D

/// 6D (design layout) → rotation matrix by Gram-Schmidt. Degenerate input (|a| ≈ 0 or b ∥ a)
/// falls back to a fixed perpendicular so the result is always a rotation.
template <class S> M3<S> rot6dToMatrix(const S* x) {
  V3<S> a(x[0], x[2], x[4]), b(x[1], x[3], x[5]);
  const S eps = S(1e-12);
  S na = a.norm();
  V3<S> c0 = na > eps ? V3<S>(a / na) : V3<S>(1, 0, 0);
  V3<S> u = b - c0.dot(b) * c0;
  S nu = u.norm();
  V3<S> c1;
  if (nu > eps) {
    c1 = u / nu;
  } else {  // any unit vector perpendicular to c0
    V3<S> t = std::abs(c0.x()) < S(0.9) ? V3<S>(1, 0, 0) : V3<S>(0, 1, 0);
    c1 = (t - c0.dot(t) * c0).normalized();
  }
  M3<S> R;
  R.col(0) = c0;
  R.col(1) = c1;
  R.col(2) = c0.cross(c1);
  return R;
}

/// Rotation matrix → 6D (first two columns, row by row).
template <class S> void matrixToRot6d(const M3<S>& R, S* x) {
  x[0] = R(0, 0); x[1] = R(0, 1);
  x[2] = R(1, 0); x[3] = R(1, 1);
  x[4] = R(2, 0); x[5] = R(2, 1);
}

/// Backward of rot6dToMatrix: given dL/dR (3×3) at input x, ACCUMULATES dL/dx into dx[6].
/// (Non-degenerate inputs; at the fallback the gradient is taken as zero.)
template <class S> void rot6dToMatrixBackward(const S* x, const M3<S>& dR, S* dx) {
  V3<S> a(x[0], x[2], x[4]), b(x[1], x[3], x[5]);
  S na = a.norm();
  if (na < S(1e-12)) return;
  V3<S> c0 = a / na;
  S d = c0.dot(b);
  V3<S> u = b - d * c0;
  S nu = u.norm();
  if (nu < S(1e-12)) return;
  V3<S> c1 = u / nu;
  // c2 = c0 × c1 → dc0 += c1 × dc2, dc1 += dc2 × c0
  V3<S> dc0 = dR.col(0), dc1 = dR.col(1), dc2 = dR.col(2);
  dc0 += c1.cross(dc2);
  dc1 += dc2.cross(c0);
  // c1 = u/|u| → du = (dc1 - c1 (c1·dc1)) / |u|
  V3<S> du = (dc1 - c1 * c1.dot(dc1)) / nu;
  // u = b - (c0·b) c0 → db = du - c0 (c0·du); dc0 += -(c0·b) du - b (c0·du)
  S c0du = c0.dot(du);
  V3<S> db = du - c0 * c0du;
  dc0 += -d * du - b * c0du;
  // c0 = a/|a|
  V3<S> da = (dc0 - c0 * c0.dot(dc0)) / na;
  dx[0] += da[0]; dx[2] += da[1]; dx[4] += da[2];
  dx[1] += db[0]; dx[3] += db[1]; dx[5] += db[2];
}

// ------------------------------------------------------------------ axis-angle

template <class S> M3<S> skew(const V3<S>& w) {
  M3<S> K;
  K << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
  return K;
}

namespace detail {
/// a = sin θ/θ, b = (1-cos θ)/θ², and their derivatives divided by θ: a' = (da/dθ)/θ,
/// b' = (db/dθ)/θ — series below a small angle so nothing divides by ~0.
template <class S> void rodriguesCoeffs(S th2, S& a, S& b, S& ap, S& bp) {
  if (th2 < S(1e-6)) {
    a = S(1) - th2 / S(6) + th2 * th2 / S(120);
    b = S(0.5) - th2 / S(24) + th2 * th2 / S(720);
    ap = S(-1) / S(3) + th2 / S(30);
    bp = S(-1) / S(12) + th2 / S(180);
  } else {
    S th = std::sqrt(th2), s = pm::sin(th), c = pm::cos(th);
    a = s / th;
    b = (S(1) - c) / th2;
    ap = (th * c - s) / (th2 * th);
    bp = (th * s - S(2) * (S(1) - c)) / (th2 * th2);
  }
}
}  // namespace detail

/// Axis-angle ω → R = I + a K + b K², K = [ω]×. Exact at ω = 0.
template <class S> M3<S> axisAngleToMatrix(const V3<S>& w) {
  S a, b, ap, bp;
  detail::rodriguesCoeffs(w.squaredNorm(), a, b, ap, bp);
  M3<S> K = skew(w);
  return M3<S>::Identity() + a * K + b * K * K;
}

/// Backward of axisAngleToMatrix: returns dL/dω given dL/dR.
template <class S> V3<S> axisAngleToMatrixBackward(const V3<S>& w, const M3<S>& dR) {
  S a, b, ap, bp;
  detail::rodriguesCoeffs(w.squaredNorm(), a, b, ap, bp);
  // ∂R/∂w_i = ap w_i K + a E_i + bp w_i K² + b (E_i K + K E_i), E_i = skew(e_i); contracted with
  // dR: ⟨dR, E_i⟩ = vee(dR)_i and ⟨dR, E_i K + K E_i⟩ = vee(dR Kᵀ + Kᵀ dR)_i, so
  // g = (ap ⟨dR,K⟩ + bp ⟨dR,K²⟩) w + a vee(dR) + b vee(dR Kᵀ + Kᵀ dR).
  const M3<S> K = skew(w), K2 = K * K;
  const M3<S> M = dR * K.transpose() + K.transpose() * dR;
  auto vee = [](const M3<S>& X) { return V3<S>(X(2, 1) - X(1, 2), X(0, 2) - X(2, 0), X(1, 0) - X(0, 1)); };
  const S c = ap * (dR.array() * K.array()).sum() + bp * (dR.array() * K2.array()).sum();
  return V3<S>(c * w + a * vee(dR) + b * vee(M));
}

/// Unit quaternion from a rotation matrix (Shepperd: pivot on the largest diagonal term, so it
/// is accurate for every angle, π included). Returned with w ≥ 0.
template <class S> Eigen::Quaternion<S> matrixToQuaternion(const M3<S>& R) {
  S tr = R.trace();
  S qw, qx, qy, qz;
  if (tr > R(0, 0) && tr > R(1, 1) && tr > R(2, 2)) {
    S s = std::sqrt(tr + S(1)) * S(2);
    qw = S(0.25) * s; qx = (R(2, 1) - R(1, 2)) / s; qy = (R(0, 2) - R(2, 0)) / s; qz = (R(1, 0) - R(0, 1)) / s;
  } else if (R(0, 0) > R(1, 1) && R(0, 0) > R(2, 2)) {
    S s = std::sqrt(S(1) + R(0, 0) - R(1, 1) - R(2, 2)) * S(2);
    qw = (R(2, 1) - R(1, 2)) / s; qx = S(0.25) * s; qy = (R(0, 1) + R(1, 0)) / s; qz = (R(0, 2) + R(2, 0)) / s;
  } else if (R(1, 1) > R(2, 2)) {
    S s = std::sqrt(S(1) + R(1, 1) - R(0, 0) - R(2, 2)) * S(2);
    qw = (R(0, 2) - R(2, 0)) / s; qx = (R(0, 1) + R(1, 0)) / s; qy = S(0.25) * s; qz = (R(1, 2) + R(2, 1)) / s;
  } else {
    S s = std::sqrt(S(1) + R(2, 2) - R(0, 0) - R(1, 1)) * S(2);
    qw = (R(1, 0) - R(0, 1)) / s; qx = (R(0, 2) + R(2, 0)) / s; qy = (R(1, 2) + R(2, 1)) / s; qz = S(0.25) * s;
  }
  Eigen::Quaternion<S> q(qw, qx, qy, qz);
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  return q;
}

/// Quaternion → axis-angle with angle in [0, π]; atan2 keeps it accurate near 0 and near π.
template <class S> V3<S> quaternionToAxisAngle(Eigen::Quaternion<S> q) {
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  V3<S> v = q.vec();
  S sn = v.norm();
  if (sn < S(1e-12)) return S(2) * v;  // small angle: ω ≈ 2 v
  S angle = S(2) * pm::atan2(sn, q.w());
  return v * (angle / sn);
}

/// Rotation matrix → axis-angle, angle in [0, π] (at exactly π either sign is the same rotation).
template <class S> V3<S> matrixToAxisAngle(const M3<S>& R) {
  return quaternionToAxisAngle(matrixToQuaternion(R));
}

template <class S> Eigen::Quaternion<S> axisAngleToQuaternion(const V3<S>& w) {
  S th = w.norm();
  if (th < S(1e-12)) {
    Eigen::Quaternion<S> q(S(1), w.x() / 2, w.y() / 2, w.z() / 2);
    return q.normalized();
  }
  V3<S> axis = w / th;
  S s = pm::sin(th / 2);
  return Eigen::Quaternion<S>(pm::cos(th / 2), axis.x() * s, axis.y() * s, axis.z() * s);
}

/// Spherical linear interpolation along the shorter arc; falls back to normalized lerp when
/// the two are nearly equal (sin θ ≈ 0). u = 0 → a, u = 1 → b (or -b, the same rotation).
template <class S>
Eigen::Quaternion<S> slerp(const Eigen::Quaternion<S>& a, Eigen::Quaternion<S> b, S u) {
  S d = a.dot(b);
  if (d < 0) { b.coeffs() = -b.coeffs(); d = -d; }
  if (d > S(0.9995)) {
    Eigen::Quaternion<S> q;
    q.coeffs() = a.coeffs() + u * (b.coeffs() - a.coeffs());
    return q.normalized();
  }
  S th = pm::acos(std::min(d, S(1)));
  S s = pm::sin(th);
  S wa = pm::sin((S(1) - u) * th) / s, wb = pm::sin(u * th) / s;
  Eigen::Quaternion<S> q;
  q.coeffs() = wa * a.coeffs() + wb * b.coeffs();
  return q;
}

/// Yaw (heading, radians) of a rotation: angle about +Y of its forward axis R·ez projected on
/// the floor, 0 = facing +Z, π/2 = facing +X.
template <class S> S headingOf(const M3<S>& R) {
  V3<S> f = R.col(2);
  return pm::atan2(f.x(), f.z());
}

/// Rotation about +Y by a heading angle (radians).
template <class S> M3<S> rotationY(S h) {
  S c = pm::cos(h), s = pm::sin(h);
  M3<S> R;
  R << c, 0, s, 0, 1, 0, -s, 0, c;
  return R;
}

}  // namespace lm
