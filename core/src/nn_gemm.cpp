// nn GEMM kernels (see nn_internal.h), one source for every target: GCC / clang vector
// extensions → SSE / AVX natively, simd128 in WebAssembly. Every output element accumulates its k
// terms in one fixed order, independent of blocking and of the vector width, so the native CLI and
// the wasm module compute bit-identical products (Eigen's blocked GEMM sums in an order that
// depends on cache sizes and packet width, and Eigen has no wasm SIMD backend).
#include "nn_internal.h"

#include <algorithm>
#if defined(__AVX__)
#include <immintrin.h>
#endif

namespace lm::nn::detail {

namespace {
typedef float v4 __attribute__((vector_size(16), aligned(4)));  // unaligned loads/stores allowed
inline v4 load(const float* p) { return *reinterpret_cast<const v4*>(p); }
inline void store(float* p, v4 v) { *reinterpret_cast<v4*>(p) = v; }
inline v4 splat(float x) { return v4{x, x, x, x}; }
inline float hsum(v4 v) { return (v[0] + v[1]) + (v[2] + v[3]); }
}  // namespace

bool gemmAvailable() { return true; }

namespace {
// The NN / TN kernel, generic in the vector type V of W floats: 4 rows × 2W columns per block,
// each C element = (Σ_k in order, from 0) + C. The per-element order does not depend on W, so the
// native build can use 256-bit vectors where wasm has 128-bit ones and still match it bit for bit.
// AT: element (i, k) of the left factor is A[k·lda + i] (Aᵀ·B) instead of A[i·lda + k].
template <class V, int W, bool AT>
void gemmRows(int M, int N, int K, const float* A, int lda, const float* B, int ldb, float* C, int ldc, bool acc) {
  auto a = [&](int i, int k) { return AT ? A[std::size_t(k) * lda + i] : A[std::size_t(i) * lda + k]; };
  auto ld = [](const float* p) {
    V v;
    __builtin_memcpy(&v, p, sizeof v);
    return v;
  };
  auto st = [](float* p, V v) { __builtin_memcpy(p, &v, sizeof v); };
  const int NB = N - N % (2 * W);
  int i = 0;
  for (; i + 4 <= M; i += 4) {
    float *c0 = C + std::size_t(i) * ldc, *c1 = c0 + ldc, *c2 = c1 + ldc, *c3 = c2 + ldc;
    for (int j = 0; j < NB; j += 2 * W) {
      V s00 = {}, s01 = {}, s10 = {}, s11 = {}, s20 = {}, s21 = {}, s30 = {}, s31 = {};
      const float* b = B + j;
      for (int k = 0; k < K; ++k, b += ldb) {
        const V b0 = ld(b), b1 = ld(b + W);
        const float x0 = a(i, k), x1 = a(i + 1, k), x2 = a(i + 2, k), x3 = a(i + 3, k);
        s00 += x0 * b0, s01 += x0 * b1, s10 += x1 * b0, s11 += x1 * b1;
        s20 += x2 * b0, s21 += x2 * b1, s30 += x3 * b0, s31 += x3 * b1;
      }
      if (acc) {
        s00 += ld(c0 + j), s01 += ld(c0 + j + W), s10 += ld(c1 + j), s11 += ld(c1 + j + W);
        s20 += ld(c2 + j), s21 += ld(c2 + j + W), s30 += ld(c3 + j), s31 += ld(c3 + j + W);
      }
      st(c0 + j, s00), st(c0 + j + W, s01), st(c1 + j, s10), st(c1 + j + W, s11);
      st(c2 + j, s20), st(c2 + j + W, s21), st(c3 + j, s30), st(c3 + j + W, s31);
    }
  }
  for (; i < M; ++i) {
    float* c = C + std::size_t(i) * ldc;
    for (int j = 0; j < NB; j += 2 * W) {
      V s0 = {}, s1 = {};
      const float* b = B + j;
      for (int k = 0; k < K; ++k, b += ldb) {
        const float x = a(i, k);
        s0 += x * ld(b), s1 += x * ld(b + W);
      }
      if (acc) s0 += ld(c + j), s1 += ld(c + j + W);
      st(c + j, s0), st(c + j + W, s1);
    }
  }
  // the last N mod 2W columns, element by element in the same order
  for (int r = 0; r < M; ++r)
    for (int j = NB; j < N; ++j) {
      float s = 0;
      for (int k = 0; k < K; ++k) s += a(r, k) * B[std::size_t(k) * ldb + j];
      float& c = C[std::size_t(r) * ldc + j];
      c = acc ? c + s : s;
    }
}

#if defined(__AVX__)
typedef float vWide __attribute__((vector_size(32)));
constexpr int kWide = 8;
#else
typedef float vWide __attribute__((vector_size(16)));
constexpr int kWide = 4;
#endif
}  // namespace

// C[M×N] (+)= A[M×K] · B[K×N], all row-major with the given leading dimensions.
void gemmNN(int M, int N, int K, const float* A, int lda, const float* B, int ldb, float* C, int ldc, bool acc) {
  gemmRows<vWide, kWide, false>(M, N, K, A, lda, B, ldb, C, ldc, acc);
}

// C[M×N] (+)= A[K×M]ᵀ · B[K×N] (the weight gradients of the training graph).
void gemmTN(int M, int N, int K, const float* A, int lda, const float* B, int ldb, float* C, int ldc, bool acc) {
  gemmRows<vWide, kWide, true>(M, N, K, A, lda, B, ldb, C, ldc, acc);
}

// C[M×N] (+)= A[M×K] · B[N×K]ᵀ: dot products of contiguous rows, four rows of A at a time.
void gemmNT(int M, int N, int K, const float* A, int lda, const float* B, int ldb, float* C, int ldc, bool acc) {
  const int K4 = K & ~3;
  auto tail = [&](const float* a, const float* b) {
    float s = 0;
    for (int k = K4; k < K; ++k) s += a[k] * b[k];
    return s;
  };
  int i = 0;
  for (; i + 4 <= M; i += 4) {
    const float *a0 = A + std::size_t(i) * lda, *a1 = a0 + lda, *a2 = a1 + lda, *a3 = a2 + lda;
    int j = 0;
#if defined(__AVX__)
    // Natively, two outputs per 256-bit register: lanes 0-3 hold output j's four partial sums,
    // lanes 4-7 output j+1's — the same per-lane order as the 128-bit loop below, twice as wide.
    for (; j + 4 <= N; j += 4) {
      const float *b0 = B + std::size_t(j) * ldb, *b1 = b0 + ldb, *b2 = b1 + ldb, *b3 = b2 + ldb;
      __m256 s00 = _mm256_setzero_ps(), s01 = s00, s10 = s00, s11 = s00, s20 = s00, s21 = s00, s30 = s00, s31 = s00;
      for (int k = 0; k < K4; k += 4) {
        const __m256 w01 = _mm256_set_m128(_mm_loadu_ps(b1 + k), _mm_loadu_ps(b0 + k));
        const __m256 w23 = _mm256_set_m128(_mm_loadu_ps(b3 + k), _mm_loadu_ps(b2 + k));
        const __m256 x0 = _mm256_broadcast_ps(reinterpret_cast<const __m128*>(a0 + k));
        const __m256 x1 = _mm256_broadcast_ps(reinterpret_cast<const __m128*>(a1 + k));
        const __m256 x2 = _mm256_broadcast_ps(reinterpret_cast<const __m128*>(a2 + k));
        const __m256 x3 = _mm256_broadcast_ps(reinterpret_cast<const __m128*>(a3 + k));
        s00 = _mm256_add_ps(s00, _mm256_mul_ps(x0, w01)), s01 = _mm256_add_ps(s01, _mm256_mul_ps(x0, w23));
        s10 = _mm256_add_ps(s10, _mm256_mul_ps(x1, w01)), s11 = _mm256_add_ps(s11, _mm256_mul_ps(x1, w23));
        s20 = _mm256_add_ps(s20, _mm256_mul_ps(x2, w01)), s21 = _mm256_add_ps(s21, _mm256_mul_ps(x2, w23));
        s30 = _mm256_add_ps(s30, _mm256_mul_ps(x3, w01)), s31 = _mm256_add_ps(s31, _mm256_mul_ps(x3, w23));
      }
      const float* ar[4] = {a0, a1, a2, a3};
      const float* bc[4] = {b0, b1, b2, b3};
      const __m256 acc2[4][2] = {{s00, s01}, {s10, s11}, {s20, s21}, {s30, s31}};
      for (int q = 0; q < 4; ++q)
        for (int h = 0; h < 2; ++h) {
          float l[8];
          _mm256_storeu_ps(l, acc2[q][h]);
          for (int u = 0; u < 2; ++u) {
            const int jj = 2 * h + u;
            const float r = ((l[4 * u] + l[4 * u + 1]) + (l[4 * u + 2] + l[4 * u + 3])) + tail(ar[q], bc[jj]);
            float& c = C[std::size_t(i + q) * ldc + j + jj];
            c = acc ? c + r : r;
          }
        }
    }
#endif
    for (; j < N; ++j) {
      const float* b = B + std::size_t(j) * ldb;
      v4 s0 = splat(0), s1 = splat(0), s2 = splat(0), s3 = splat(0);
      for (int k = 0; k < K4; k += 4) {
        const v4 w = load(b + k);
        s0 += load(a0 + k) * w, s1 += load(a1 + k) * w, s2 += load(a2 + k) * w, s3 += load(a3 + k) * w;
      }
      const float r[4] = {hsum(s0) + tail(a0, b), hsum(s1) + tail(a1, b), hsum(s2) + tail(a2, b), hsum(s3) + tail(a3, b)};
      for (int q = 0; q < 4; ++q) {
        float& c = C[std::size_t(i + q) * ldc + j];
        c = acc ? c + r[q] : r[q];
      }
    }
  }
  for (; i < M; ++i) {
    const float* a = A + std::size_t(i) * lda;
    for (int j = 0; j < N; ++j) {
      const float* b = B + std::size_t(j) * ldb;
      v4 s = splat(0);
      for (int k = 0; k < K4; k += 4) s += load(a + k) * load(b + k);
      float& c = C[std::size_t(i) * ldc + j];
      const float r = hsum(s) + tail(a, b);
      c = acc ? c + r : r;
    }
  }
}


}  // namespace lm::nn::detail
