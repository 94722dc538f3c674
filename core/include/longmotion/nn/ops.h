// longmotion nn — differentiable operations. Each takes Vars of one tape, computes its value
// immediately and records its backward. Shapes use the Tensor layout of tensor.h ([B, F],
// [B, N, F], [B, T, F]); "axis" accepts negative values (-1 = last). Every op throws lm::Error
// "<op>: <reason> <shapes>" on bad shapes. Every op's gradient is checked against finite
// differences in tests/test_nn_ops.cpp.
#pragma once
#include <vector>

#include "longmotion/nn/tape.h"

namespace lm::nn {

// ---------------------------------------------------------------- linear algebra
/// a [..., K] × b [K, N] → [..., N]  (b must be 2-D; a's leading dims are batch).
Var matmul(Var a, Var b);
/// x [..., in] · Wᵀ + bias → [..., out]; W is [out, in] (PyTorch layout), bias [out] or none.
Var linear(Var x, Var W, Var bias = Var());

// ---------------------------------------------------------------- elementwise, broadcasting
/// NumPy broadcasting (shapes aligned at the last dim; each dim equal or 1). Result has the
/// broadcast shape; backward sums over the broadcast dims.
Var add(Var a, Var b);
Var sub(Var a, Var b);
Var mul(Var a, Var b);
Var scale(Var a, float s);          ///< s · a
Var addScalar(Var a, float s);      ///< a + s
Var relu(Var a);
Var leakyRelu(Var a, float slope = 0.01f);
Var tanh(Var a);
Var sigmoid(Var a);
Var exp(Var a);
Var log(Var a);                     ///< natural log; non-positive inputs give -inf/NaN (not checked)
Var square(Var a);
Var abs(Var a);                     ///< gradient sign(a), 0 at 0

// ---------------------------------------------------------------- shape
/// Concatenates along axis; all other dims must match. At least one input.
Var concat(const std::vector<Var>& xs, int axis);
/// x restricted to [start, start + length) along axis.
Var slice(Var x, int axis, int start, int length);
/// Same data, new shape (numel must match).
Var reshape(Var x, const Shape& s);

// ---------------------------------------------------------------- reductions
Var sum(Var x);                     ///< → scalar (rank 0)
Var sum(Var x, int axis);           ///< removes axis
Var mean(Var x);                    ///< → scalar
Var mean(Var x, int axis);          ///< removes axis
/// x [B, N, F] → [B, F]: max over the points axis; backward routes to the argmax (first on ties).
Var maxOverPoints(Var x);
/// x [B, N, F] → [B, N, F]: per (batch, feature) normalization over points, (x - μ) / sqrt(σ² + eps)
/// with biased σ² (PyTorch InstanceNorm1d, affine = false). Needs N ≥ 1.
Var instanceNorm(Var x, float eps = 1e-5f);

// ---------------------------------------------------------------- geometry and VAE
/// x [..., 6] (the 6D layout of rotations.h) → [..., 3, 3] rotation matrices (row-major R), via
/// lm::rot6dToMatrix / rot6dToMatrixBackward.
Var rot6dToMatrix(Var x);
/// KL(N(mu, exp(logvar)) || N(0, I)) summed over the last dim: [..., D] → [...].
Var klDiagGaussian(Var mu, Var logvar);
/// z = mu + exp(logvar / 2) · ε, ε ~ N(0, I) drawn now from rng (row-major order). Same shapes.
Var reparameterize(Var mu, Var logvar, Rng& rng);
/// mean |a − b| and mean (a − b)² over all elements (same shapes or broadcastable).
Var l1Loss(Var a, Var b);
Var mseLoss(Var a, Var b);

// ---------------------------------------------------------------- LSTM (PyTorch gate order i, f, g, o)
struct LstmWeights {
  Var wih;  ///< [4H, I]
  Var whh;  ///< [4H, H]
  Var bih;  ///< [4H] or none
  Var bhh;  ///< [4H] or none
};
struct LstmState {
  Var h;    ///< [B, H]; none = zeros
  Var c;    ///< [B, H]; none = zeros
};
/// One LSTM step: x [B, I] and the previous state → new state (PyTorch nn.LSTMCell semantics).
LstmState lstmCell(Var x, const LstmState& prev, const LstmWeights& w);
/// Runs over x [B, T, I] forward in time (or reversed) → hidden states [B, T, H] in the original
/// time order. init: initial state (none = zeros); last: if given, receives the final state.
Var lstm(Var x, const LstmWeights& w, bool reverse = false, LstmState init = {}, LstmState* last = nullptr);
/// Bidirectional: concat(forward [B,T,H], reverse [B,T,H]) on the last axis → [B, T, 2H]
/// (PyTorch nn.LSTM(bidirectional=True, batch_first=True) output).
Var bilstm(Var x, const LstmWeights& fwd, const LstmWeights& bwd);

// ---------------------------------------------------------------- sugar
inline Var operator+(Var a, Var b) { return add(a, b); }
inline Var operator-(Var a, Var b) { return sub(a, b); }
inline Var operator*(Var a, Var b) { return mul(a, b); }
inline Var operator*(Var a, float s) { return scale(a, s); }
inline Var operator*(float s, Var a) { return scale(a, s); }

}  // namespace lm::nn
