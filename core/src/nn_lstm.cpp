// longmotion nn — LSTM cell and (bi-)LSTM over a sequence, composed of tape ops (so their
// gradients follow from the checked primitives). PyTorch gate order: i, f, g, o.
#include "nn_internal.h"

namespace lm::nn {

namespace {
int hiddenOf(const LstmWeights& w) {
  if (!w.wih.valid() || !w.whh.valid()) throw Error("lstm: weights wih and whh are required");
  const Shape &si = w.wih.shape(), &sh = w.whh.shape();
  if (si.rank != 2 || sh.rank != 2 || sh.d[0] != 4 * sh.d[1] || si.d[0] != sh.d[0])
    throw Error("lstm: need wih [4H, I] and whh [4H, H], got " + si.str() + " and " + sh.str());
  return sh.d[1];
}

// gates [B, 4H] (x and h projections summed) → new state
LstmState cellFromGates(Var gates, const LstmState& prev, int H) {
  Var i = sigmoid(slice(gates, -1, 0, H));
  Var f = sigmoid(slice(gates, -1, H, H));
  Var g = tanh(slice(gates, -1, 2 * H, H));
  Var o = sigmoid(slice(gates, -1, 3 * H, H));
  Var c = mul(i, g);
  if (prev.c.valid()) c = add(mul(f, prev.c), c);
  Var h = mul(o, tanh(c));
  return LstmState{h, c};
}
}  // namespace

LstmState lstmCell(Var x, const LstmState& prev, const LstmWeights& w) {
  int H = hiddenOf(w);
  if (x.shape().rank != 2 || x.shape().d[1] != w.wih.shape().d[1])
    throw Error("lstmCell: need x [B, " + std::to_string(w.wih.shape().d[1]) + "], got " + x.shape().str());
  Var gates = linear(x, w.wih, w.bih);
  if (prev.h.valid()) gates = add(gates, linear(prev.h, w.whh, w.bhh));
  else if (w.bhh.valid()) gates = add(gates, w.bhh);
  return cellFromGates(gates, prev, H);
}

Var lstm(Var x, const LstmWeights& w, bool reverse, LstmState init, LstmState* last) {
  int H = hiddenOf(w);
  const Shape& s = x.shape();
  if (s.rank != 3 || s.d[2] != w.wih.shape().d[1] || s.d[1] < 1)
    throw Error("lstm: need x [B, T >= 1, " + std::to_string(w.wih.shape().d[1]) + "], got " + s.str());
  int B = s.d[0], T = s.d[1];
  // all input projections in one matmul: [B, T, 4H]
  Var xp = linear(x, w.wih, w.bih);
  if (w.bhh.valid()) xp = add(xp, w.bhh);
  std::vector<Var> hs(static_cast<size_t>(T));
  LstmState st = init;
  for (int k = 0; k < T; ++k) {
    int tt = reverse ? T - 1 - k : k;
    Var gates = reshape(slice(xp, 1, tt, 1), Shape{B, 4 * H});
    if (st.h.valid()) gates = add(gates, linear(st.h, w.whh));
    st = cellFromGates(gates, st, H);
    hs[size_t(tt)] = reshape(st.h, Shape{B, 1, H});
  }
  if (last) *last = st;
  return T == 1 ? hs[0] : concat(hs, 1);
}

Var bilstm(Var x, const LstmWeights& fwd, const LstmWeights& bwd) {
  return concat({lstm(x, fwd, false), lstm(x, bwd, true)}, -1);
}

}  // namespace lm::nn
