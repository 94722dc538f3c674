// longmotion — elementary functions with the same bits on every target.
//
// Why: the native CLI (glibc's libm, Eigen's vectorized tanh/exp) and the WebAssembly module
// (musl's libm, scalar Eigen) rounded exp, tanh, sin, atan2, … differently in the last bit, and
// the MotionOptimizer's Adam steps turn a 1e-7 difference into millimetres. These are computed
// only with +, −, ×, ÷, sqrt, floor, frexp and ldexp in double — operations IEEE 754 rounds
// exactly — in one fixed order, so every build gives identical results (with FMA contraction
// off, see CMakeLists.txt). The float overloads evaluate in double and round once: within 1 ulp
// of the true value (tests/test_portable_math.cpp checks them against libm over their domains).
// NaN in → NaN out; the limits at ±inf are kept. Not for |x| > 1e9 in sin / cos (the two-step
// argument reduction loses accuracy there; nothing here needs it).
#pragma once
#include <cmath>
#include <limits>

namespace lm::pm {

namespace detail {
constexpr double kLn2Hi = 6.93147180369123816490e-01;  // ln 2 split so k·kLn2Hi is exact for |k| < 2^20
constexpr double kLn2Lo = 1.90821492927058770002e-10;
constexpr double kInvLn2 = 1.44269504088896338700e+00;
constexpr double kPiO2_1 = 1.57079632673412561417e+00;  // π/2 in three parts (fdlibm's split)
constexpr double kPiO2_2 = 6.07710050630396597660e-11;
constexpr double kPiO2_3 = 2.02226624871116645580e-21;
constexpr double kTwoOPi = 6.36619772367581382433e-01;
constexpr double kPi = 3.14159265358979311600e+00;
constexpr double kPiO2 = 1.57079632679489655800e+00;
constexpr double kPiO4 = 7.85398163397448278999e-01;
constexpr double kTanPiO8 = 4.14213562373095145475e-01;

// Horner's rule over c[0..n): ((c0·z + c1)·z + …) + c[n−1], in that order.
template <int N>
inline double horner(const double (&c)[N], double z) {
  double p = c[0];
  for (int k = 1; k < N; ++k) p = p * z + c[k];
  return p;
}

// e^r − 1 for |r| ≤ 0.5 (Taylor to r^17: truncation < 2e-17 relative).
inline double expm1Small(double r) {
  static constexpr double c[] = {1.0 / 355687428096000.0, 1.0 / 20922789888000.0, 1.0 / 1307674368000.0,
                                 1.0 / 87178291200.0,     1.0 / 6227020800.0,     1.0 / 479001600.0,
                                 1.0 / 39916800.0,        1.0 / 3628800.0,        1.0 / 362880.0,
                                 1.0 / 40320.0,           1.0 / 5040.0,           1.0 / 720.0,
                                 1.0 / 120.0,             1.0 / 24.0,             1.0 / 6.0,
                                 0.5};
  return (horner(c, r) * r) * r + r;
}

// sin r and cos r for |r| ≤ π/4 (Taylor to r^19 / r^18).
inline double sinKernel(double r) {
  static constexpr double c[] = {-1.0 / 121645100408832000.0, 1.0 / 355687428096000.0, -1.0 / 1307674368000.0,
                                 1.0 / 6227020800.0,          -1.0 / 39916800.0,      1.0 / 362880.0,
                                 -1.0 / 5040.0,               1.0 / 120.0,            -1.0 / 6.0};
  const double z = r * r;
  return (horner(c, z) * z) * r + r;
}
inline double cosKernel(double r) {
  static constexpr double c[] = {-1.0 / 6402373705728000.0, 1.0 / 20922789888000.0, -1.0 / 87178291200.0,
                                 1.0 / 479001600.0,         -1.0 / 3628800.0,      1.0 / 40320.0,
                                 -1.0 / 720.0,              1.0 / 24.0};
  const double z = r * r;
  return (1.0 - 0.5 * z) + ((horner(c, z) * z) * z);
}

// Reduces x to r ∈ [−π/4, π/4] and the quadrant q (x ≈ r + q·π/2).
inline double reduceHalfPi(double x, int& q) {
  const double k = std::floor(x * kTwoOPi + 0.5);
  q = int(std::fmod(k, 4.0));
  if (q < 0) q += 4;
  return ((x - k * kPiO2_1) - k * kPiO2_2) - k * kPiO2_3;
}

// atan t for 0 ≤ t ≤ tan(π/8) (odd Taylor series to t^51: truncation < 1e-19).
inline double atanSmall(double t) {
  const double z = t * t;
  double p = 0;
  for (int n = 25; n >= 1; --n) p = p * z + ((n & 1) ? -1.0 : 1.0) / double(2 * n + 1);
  return (p * z) * t + t;
}
}  // namespace detail

/// e^x. Overflow → +inf (x > 709.78), underflow → 0.
inline double exp(double x) {
  if (x != x) return x;
  if (x > 709.782712893384) return std::numeric_limits<double>::infinity();
  if (x < -745.1332191019412) return 0.0;
  const double k = std::floor(x * detail::kInvLn2 + 0.5);
  const double r = (x - k * detail::kLn2Hi) - k * detail::kLn2Lo;  // |r| ≤ 0.35
  return std::ldexp(1.0 + detail::expm1Small(r), int(k));
}

/// e^x − 1, accurate near 0.
inline double expm1(double x) {
  if (x != x) return x;
  if (std::fabs(x) <= 0.5) return detail::expm1Small(x);
  if (x < -40) return -1.0;
  return exp(x) - 1.0;
}

/// ln x. x = 0 → −inf, x < 0 → NaN, +inf → +inf.
inline double log(double x) {
  if (x != x || x < 0) return std::numeric_limits<double>::quiet_NaN();
  if (x == 0) return -std::numeric_limits<double>::infinity();
  if (x == std::numeric_limits<double>::infinity()) return x;
  int e = 0;
  double m = std::frexp(x, &e);  // x = m·2^e, m ∈ [0.5, 1)
  if (m < 0.70710678118654752440) m *= 2.0, e -= 1;  // m ∈ [√½, √2)
  const double f = m - 1.0, s = f / (2.0 + f), z = s * s;  // ln m = 2 atanh s, |s| ≤ 0.172
  double p = 0;
  for (int n = 12; n >= 1; --n) p = p * z + 1.0 / double(2 * n + 1);
  const double lnm = 2.0 * ((p * z) * s + s);
  return double(e) * detail::kLn2Hi + (double(e) * detail::kLn2Lo + lnm);
}

/// sin x and cos x.
inline double sin(double x) {
  if (!std::isfinite(x)) return std::numeric_limits<double>::quiet_NaN();
  int q;
  const double r = detail::reduceHalfPi(x, q);
  switch (q) {
    case 0: return detail::sinKernel(r);
    case 1: return detail::cosKernel(r);
    case 2: return -detail::sinKernel(r);
    default: return -detail::cosKernel(r);
  }
}
inline double cos(double x) {
  if (!std::isfinite(x)) return std::numeric_limits<double>::quiet_NaN();
  int q;
  const double r = detail::reduceHalfPi(x, q);
  switch (q) {
    case 0: return detail::cosKernel(r);
    case 1: return -detail::sinKernel(r);
    case 2: return -detail::cosKernel(r);
    default: return detail::sinKernel(r);
  }
}

/// atan x ∈ [−π/2, π/2].
inline double atan(double x) {
  if (x != x) return x;
  const bool neg = x < 0;
  double t = neg ? -x : x, base = 0;
  bool inv = false;
  if (t > 1.0) t = 1.0 / t, inv = true;  // atan t = π/2 − atan(1/t)
  if (t > detail::kTanPiO8) t = (t - 1.0) / (t + 1.0), base = detail::kPiO4;  // π/4 + atan((t−1)/(t+1))
  double a = base + (t < 0 ? -detail::atanSmall(-t) : detail::atanSmall(t));
  if (inv) a = detail::kPiO2 - a;
  return neg ? -a : a;
}

/// atan2(y, x) ∈ [−π, π], the angle of (x, y); atan2(±0, x ≥ +0) = ±0, atan2(±0, x < 0) = ±π.
inline double atan2(double y, double x) {
  if (x != x || y != y) return x + y;
  if (y == 0) return (x > 0 || (x == 0 && !std::signbit(x))) ? y : (std::signbit(y) ? -detail::kPi : detail::kPi);
  if (x == 0) return y > 0 ? detail::kPiO2 : -detail::kPiO2;
  if (std::isinf(x) || std::isinf(y)) return std::atan2(y, x);  // exact limits (multiples of π/4)
  const double fx = std::fabs(x), fy = std::fabs(y);
  double a = fy <= fx ? atan(fy / fx) : detail::kPiO2 - atan(fx / fy);  // angle in [0, π/2]
  if (x < 0) a = detail::kPi - a;
  return y < 0 ? -a : a;
}

/// asin x, acos x for x ∈ [−1, 1] (NaN outside).
inline double asin(double x) {
  if (!(std::fabs(x) <= 1.0)) return std::numeric_limits<double>::quiet_NaN();
  return atan2(x, std::sqrt((1.0 - x) * (1.0 + x)));
}
inline double acos(double x) {
  if (!(std::fabs(x) <= 1.0)) return std::numeric_limits<double>::quiet_NaN();
  return atan2(std::sqrt((1.0 - x) * (1.0 + x)), x);
}

/// tanh x.
inline double tanh(double x) {
  if (x != x) return x;
  const double a = std::fabs(x);
  if (a > 22.0) return x > 0 ? 1.0 : -1.0;
  const double e = expm1(2.0 * a);  // tanh a = (e^{2a} − 1) / (e^{2a} + 1)
  const double t = e / (e + 2.0);
  return x < 0 ? -t : t;
}

/// 1 / (1 + e^−x).
inline double sigmoid(double x) { return 1.0 / (1.0 + exp(-x)); }

/// b^n for an integer n ≥ 0 (binary powering; exact when the result is representable).
inline double powInt(double b, long n) {
  double r = 1.0;
  while (n > 0) {
    if (n & 1) r *= b;
    b *= b;
    n >>= 1;
  }
  return r;
}

/// b^x for b > 0 (e^{x ln b}).
inline double pow(double b, double x) { return exp(x * log(b)); }

// float: evaluated in double, rounded once.
inline float exp(float x) { return float(exp(double(x))); }
inline float log(float x) { return float(log(double(x))); }
inline float sin(float x) { return float(sin(double(x))); }
inline float cos(float x) { return float(cos(double(x))); }
inline float atan(float x) { return float(atan(double(x))); }
inline float atan2(float y, float x) { return float(atan2(double(y), double(x))); }
inline float asin(float x) { return float(asin(double(x))); }
inline float acos(float x) { return float(acos(double(x))); }
inline float tanh(float x) { return float(tanh(double(x))); }
inline float sigmoid(float x) { return float(sigmoid(double(x))); }

}  // namespace lm::pm
