// longmotion nn — internal: op codes and the per-file backward dispatchers (not installed API).
#pragma once
#include "longmotion/nn/ops.h"
#include "longmotion/portable_math.h"

namespace lm::nn::detail {

enum Op : int {
  kLeaf = 0, kParam, kCustom,
  // nn_ops.cpp
  kMatMul, kLinear, kAdd, kSub, kMul, kScale, kAddScalar, kRelu, kLeakyRelu, kTanh, kSigmoid, kExp,
  kLog, kSquare, kAbs, kConcat, kSlice, kReshape, kSumAll, kSumAxis,
  // nn_ops_special.cpp
  kMaxPoints, kInstanceNorm, kRot6d, kKl, kReparam,
  kOpCount
};

/// Each returns true if it handled node id's backward.
bool backwardBasic(Tape& t, int id);
bool backwardSpecial(Tape& t, int id);

/// GEMM kernels with a fixed summation order on every target (nn_gemm.cpp): the forward products
/// and the input gradients (what inference and the MotionOptimizer run) go through them, so native
/// and wasm agree bit for bit. Row-major operands with leading dimensions; acc: C += product, else
/// C = product. gemmAvailable() is always true (kept for the bench's Eigen comparison).
bool gemmAvailable();
void gemmNN(int M, int N, int K, const float* A, int lda, const float* B, int ldb, float* C, int ldc, bool acc);  ///< A·B
void gemmNT(int M, int N, int K, const float* A, int lda, const float* B, int ldb, float* C, int ldc, bool acc);  ///< A·Bᵀ
void gemmTN(int M, int N, int K, const float* A, int lda, const float* B, int ldb, float* C, int ldc, bool acc);  ///< Aᵀ·B, A is K×M

/// Tape of the first valid var; throws "<what>: ..." if any is none or from another tape.
Tape& tapeOf(const char* what, std::initializer_list<Var> vs);

}  // namespace lm::nn::detail
