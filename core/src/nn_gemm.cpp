// nn GEMM kernels for WebAssembly (see nn_internal.h). Eigen 3.4 has no wasm SIMD backend, so
// in wasm its products run scalar; these use 128-bit vectors (clang vector extensions →
// simd128) for the three products inference and the MotionOptimizer need. Every output element
// accumulates its k terms in a fixed order, independent of blocking.
#include "nn_internal.h"

#include <algorithm>

namespace lm::nn::detail {

#if defined(__wasm_simd128__)

namespace {
typedef float v4 __attribute__((vector_size(16), aligned(4)));  // unaligned loads/stores allowed
inline v4 load(const float* p) { return *reinterpret_cast<const v4*>(p); }
inline void store(float* p, v4 v) { *reinterpret_cast<v4*>(p) = v; }
inline v4 splat(float x) { return v4{x, x, x, x}; }
inline float hsum(v4 v) { return (v[0] + v[1]) + (v[2] + v[3]); }
}  // namespace

bool gemmAvailable() { return true; }

// C[M×N] (+)= A[M×K] · B[K×N], all row-major with the given leading dimensions.
void gemmNN(int M, int N, int K, const float* A, int lda, const float* B, int ldb, float* C, int ldc, bool acc) {
  const int N8 = N & ~7;
  int i = 0;
  for (; i + 4 <= M; i += 4) {
    const float *a0 = A + std::size_t(i) * lda, *a1 = a0 + lda, *a2 = a1 + lda, *a3 = a2 + lda;
    float *c0 = C + std::size_t(i) * ldc, *c1 = c0 + ldc, *c2 = c1 + ldc, *c3 = c2 + ldc;
    for (int j = 0; j < N8; j += 8) {
      v4 s00 = splat(0), s01 = splat(0), s10 = splat(0), s11 = splat(0), s20 = splat(0), s21 = splat(0), s30 = splat(0),
         s31 = splat(0);
      const float* b = B + j;
      for (int k = 0; k < K; ++k, b += ldb) {
        const v4 b0 = load(b), b1 = load(b + 4);
        const v4 x0 = splat(a0[k]), x1 = splat(a1[k]), x2 = splat(a2[k]), x3 = splat(a3[k]);
        s00 += x0 * b0, s01 += x0 * b1, s10 += x1 * b0, s11 += x1 * b1;
        s20 += x2 * b0, s21 += x2 * b1, s30 += x3 * b0, s31 += x3 * b1;
      }
      if (acc) {
        s00 += load(c0 + j), s01 += load(c0 + j + 4), s10 += load(c1 + j), s11 += load(c1 + j + 4);
        s20 += load(c2 + j), s21 += load(c2 + j + 4), s30 += load(c3 + j), s31 += load(c3 + j + 4);
      }
      store(c0 + j, s00), store(c0 + j + 4, s01), store(c1 + j, s10), store(c1 + j + 4, s11);
      store(c2 + j, s20), store(c2 + j + 4, s21), store(c3 + j, s30), store(c3 + j + 4, s31);
    }
    for (int j = N8; j < N; ++j)
      for (int r = 0; r < 4; ++r) {
        const float* a = A + std::size_t(i + r) * lda;
        float s = 0;
        for (int k = 0; k < K; ++k) s += a[k] * B[std::size_t(k) * ldb + j];
        float& c = C[std::size_t(i + r) * ldc + j];
        c = acc ? c + s : s;
      }
  }
  for (; i < M; ++i) {
    const float* a = A + std::size_t(i) * lda;
    float* c = C + std::size_t(i) * ldc;
    for (int j = 0; j < N8; j += 8) {
      v4 s0 = splat(0), s1 = splat(0);
      const float* b = B + j;
      for (int k = 0; k < K; ++k, b += ldb) s0 += splat(a[k]) * load(b), s1 += splat(a[k]) * load(b + 4);
      if (acc) s0 += load(c + j), s1 += load(c + j + 4);
      store(c + j, s0), store(c + j + 4, s1);
    }
    for (int j = N8; j < N; ++j) {
      float s = 0;
      for (int k = 0; k < K; ++k) s += a[k] * B[std::size_t(k) * ldb + j];
      c[j] = acc ? c[j] + s : s;
    }
  }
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
    for (int j = 0; j < N; ++j) {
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

#else

bool gemmAvailable() { return false; }
void gemmNN(int, int, int, const float*, int, const float*, int, float*, int, bool) {
  throw Error("gemmNN: built without wasm SIMD (native builds use Eigen)");
}
void gemmNT(int, int, int, const float*, int, const float*, int, float*, int, bool) {
  throw Error("gemmNT: built without wasm SIMD (native builds use Eigen)");
}

#endif

}  // namespace lm::nn::detail
