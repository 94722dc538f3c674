// portable_math.h: accuracy against glibc's libm over each function's domain, special values,
// and the gemm kernels against plain loops (the two pieces that make native and wasm agree).
#define BOOST_TEST_MODULE portable_math
#include <boost/test/unit_test.hpp>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "longmotion/portable_math.h"
#include "../core/src/nn_internal.h"

using namespace lm;

namespace {
// distance in units in the last place between two finite floats of the same sign region
int64_t ulps(float a, float b) {
  auto key = [](float x) {
    int32_t i;
    std::memcpy(&i, &x, 4);
    return i < 0 ? int64_t(INT32_MIN) - i : int64_t(i);
  };
  return std::llabs(key(a) - key(b));
}

template <class F, class G>
void checkFloat(const char* name, F ours, G ref, double lo, double hi, int n, int64_t maxUlps) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(lo, hi);
  int64_t worst = 0;
  for (int i = 0; i < n; ++i) {
    const float x = float(u(rng));
    const float a = ours(x), b = float(ref(double(x)));  // reference in double, rounded once
    worst = std::max(worst, ulps(a, b));
  }
  BOOST_TEST_MESSAGE(name << " on [" << lo << ", " << hi << "]: worst " << worst << " ulp");
  BOOST_TEST(worst <= maxUlps, name << ": " << worst << " ulp");
}

template <class F, class G>
void checkDouble(const char* name, F ours, G ref, double lo, double hi, int n, double maxRel) {
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> u(lo, hi);
  double worst = 0;
  for (int i = 0; i < n; ++i) {
    const double x = u(rng), a = ours(x), b = ref(x);
    worst = std::max(worst, std::abs(a - b) / std::max(std::abs(b), 1e-300));
  }
  BOOST_TEST_MESSAGE(name << " (double) on [" << lo << ", " << hi << "]: worst relative " << worst);
  BOOST_TEST(worst <= maxRel, name << ": relative " << worst);
}
}  // namespace

BOOST_AUTO_TEST_CASE(float_functions_within_one_ulp_of_libm) {
  const int n = 200000;
  checkFloat("exp", [](float x) { return pm::exp(x); }, [](double x) { return std::exp(x); }, -87, 88, n, 1);
  checkFloat("log", [](float x) { return pm::log(x); }, [](double x) { return std::log(x); }, 1e-30, 1e30, n, 1);
  checkFloat("log near 1", [](float x) { return pm::log(x); }, [](double x) { return std::log(x); }, 0.5, 2, n, 1);
  checkFloat("sin", [](float x) { return pm::sin(x); }, [](double x) { return std::sin(x); }, -100, 100, n, 1);
  checkFloat("cos", [](float x) { return pm::cos(x); }, [](double x) { return std::cos(x); }, -100, 100, n, 1);
  checkFloat("tanh", [](float x) { return pm::tanh(x); }, [](double x) { return std::tanh(x); }, -12, 12, n, 1);
  checkFloat("tanh near 0", [](float x) { return pm::tanh(x); }, [](double x) { return std::tanh(x); }, -1e-3, 1e-3, n, 1);
  checkFloat("sigmoid", [](float x) { return pm::sigmoid(x); }, [](double x) { return 1 / (1 + std::exp(-x)); }, -30, 30, n, 1);
  checkFloat("atan", [](float x) { return pm::atan(x); }, [](double x) { return std::atan(x); }, -50, 50, n, 1);
  checkFloat("asin", [](float x) { return pm::asin(x); }, [](double x) { return std::asin(x); }, -1, 1, n, 1);
  checkFloat("acos", [](float x) { return pm::acos(x); }, [](double x) { return std::acos(x); }, -1, 1, n, 1);
}

BOOST_AUTO_TEST_CASE(double_functions_close_to_libm) {
  const int n = 100000;
  checkDouble("exp", [](double x) { return pm::exp(x); }, [](double x) { return std::exp(x); }, -700, 700, n, 1e-15);
  checkDouble("log", [](double x) { return pm::log(x); }, [](double x) { return std::log(x); }, 1e-300, 1e300, n, 1e-15);
  checkDouble("log near 1", [](double x) { return pm::log(x); }, [](double x) { return std::log(x); }, 0.9, 1.1, n, 1e-14);
  checkDouble("sin", [](double x) { return pm::sin(x); }, [](double x) { return std::sin(x); }, -7, 7, n, 1e-14);
  checkDouble("cos", [](double x) { return pm::cos(x); }, [](double x) { return std::cos(x); }, -7, 7, n, 1e-14);
  checkDouble("atan2 via atan", [](double x) { return pm::atan(x); }, [](double x) { return std::atan(x); }, -1e3, 1e3, n, 1e-15);
  checkDouble("expm1", [](double x) { return pm::expm1(x); }, [](double x) { return std::expm1(x); }, -2, 2, n, 1e-15);
  BOOST_TEST(pm::powInt(0.9, 10) == 0.9 * 0.9 * 0.9 * 0.9 * 0.9 * 0.9 * 0.9 * 0.9 * 0.9 * 0.9, boost::test_tools::tolerance(1e-15));
  BOOST_TEST(pm::powInt(2.0, 30) == 1073741824.0);
  BOOST_TEST(pm::pow(2.0, 0.5) == std::sqrt(2.0), boost::test_tools::tolerance(1e-15));
}

BOOST_AUTO_TEST_CASE(atan2_quadrants_and_special_values) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-10, 10);
  double worst = 0;
  for (int i = 0; i < 100000; ++i) {
    const double y = u(rng), x = u(rng);
    worst = std::max(worst, std::abs(pm::atan2(y, x) - std::atan2(y, x)));
  }
  BOOST_TEST(worst < 1e-15);
  for (double y : {0.0, -0.0, 1.0, -1.0})
    for (double x : {0.0, -0.0, 1.0, -1.0}) {
      const double a = pm::atan2(y, x), b = std::atan2(y, x);
      BOOST_TEST(a == b, "atan2(" << y << ", " << x << ") = " << a << ", libm " << b);
      BOOST_TEST(std::signbit(a) == std::signbit(b));
    }
  BOOST_TEST(pm::atan2(1.0, std::numeric_limits<double>::infinity()) == 0.0);
  BOOST_TEST(std::isnan(pm::atan2(std::numeric_limits<double>::quiet_NaN(), 1.0)));
}

BOOST_AUTO_TEST_CASE(special_values) {
  BOOST_TEST(pm::exp(0.0) == 1.0);
  BOOST_TEST(pm::exp(1000.0) == INFINITY);
  BOOST_TEST(pm::exp(-1000.0) == 0.0);
  BOOST_TEST(std::isnan(pm::exp(double(NAN))));
  BOOST_TEST(pm::log(1.0) == 0.0);
  BOOST_TEST(pm::log(0.0) == -INFINITY);
  BOOST_TEST(std::isnan(pm::log(-1.0)));
  BOOST_TEST(pm::log(double(INFINITY)) == INFINITY);
  BOOST_TEST(pm::sin(0.0) == 0.0);
  BOOST_TEST(pm::cos(0.0) == 1.0);
  BOOST_TEST(std::isnan(pm::sin(double(INFINITY))));
  BOOST_TEST(pm::tanh(30.0) == 1.0);
  BOOST_TEST(pm::tanh(-30.0) == -1.0);
  BOOST_TEST(pm::tanh(0.0) == 0.0);
  BOOST_TEST(std::isnan(pm::acos(1.5)));
  BOOST_TEST(pm::acos(1.0) == 0.0);
  BOOST_TEST(pm::asin(1.0) == M_PI / 2, boost::test_tools::tolerance(1e-16));
  BOOST_TEST(pm::sigmoid(0.0f) == 0.5f);
}

// The kernels against plain loops in double, over sizes with every kind of tail (rows mod 4,
// columns mod 16 / 8, k mod 4), with and without accumulation.
BOOST_AUTO_TEST_CASE(gemm_kernels_match_plain_products) {
  std::mt19937 rng(10);
  std::normal_distribution<float> g(0, 1);
  for (int M : {1, 3, 4, 7, 9})
    for (int N : {1, 5, 8, 16, 19, 37})
      for (int K : {1, 3, 4, 9, 33}) {
        std::vector<float> A(size_t(M) * K), At(size_t(K) * M), B(size_t(K) * N), Bt(size_t(N) * K), C0(size_t(M) * N);
        for (auto& v : A) v = g(rng);
        for (auto& v : B) v = g(rng);
        for (auto& v : C0) v = g(rng);
        for (int i = 0; i < M; ++i)
          for (int k = 0; k < K; ++k) At[size_t(k) * M + i] = A[size_t(i) * K + k];
        for (int k = 0; k < K; ++k)
          for (int j = 0; j < N; ++j) Bt[size_t(j) * K + k] = B[size_t(k) * N + j];
        for (bool acc : {false, true}) {
          std::vector<float> cNN = C0, cNT = C0, cTN = C0;
          nn::detail::gemmNN(M, N, K, A.data(), K, B.data(), N, cNN.data(), N, acc);
          nn::detail::gemmNT(M, N, K, A.data(), K, Bt.data(), K, cNT.data(), N, acc);
          nn::detail::gemmTN(M, N, K, At.data(), M, B.data(), N, cTN.data(), N, acc);
          double worst = 0;
          for (int i = 0; i < M; ++i)
            for (int j = 0; j < N; ++j) {
              double ref = acc ? C0[size_t(i) * N + j] : 0.0;
              for (int k = 0; k < K; ++k) ref += double(A[size_t(i) * K + k]) * B[size_t(k) * N + j];
              const size_t q = size_t(i) * N + j;
              worst = std::max({worst, std::abs(cNN[q] - ref), std::abs(cNT[q] - ref), std::abs(cTN[q] - ref)});
            }
          BOOST_TEST(worst < 1e-4 * std::sqrt(double(K)), "M " << M << " N " << N << " K " << K << " acc " << acc << ": " << worst);
          // NN and TN sum the same terms in the same order: identical bits
          BOOST_TEST(std::memcmp(cNN.data(), cTN.data(), cNN.size() * 4) == 0, "NN vs TN bits, M " << M << " N " << N << " K " << K);
        }
      }
}
