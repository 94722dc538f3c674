// longmotion nn — Linear, ResBlock, MLP, PointNetEncoder, LSTM, BiLSTM.
#include <cmath>

#include "longmotion/nn/layers.h"

namespace lm::nn {

Var activate(Var x, Activation a, float slope) {
  switch (a) {
    case Activation::ReLU: return relu(x);
    case Activation::LeakyReLU: return leakyRelu(x, slope);
    case Activation::Tanh: return tanh(x);
    default: return x;
  }
}

Linear::Linear(ParamStore& ps, const std::string& name, int in_, int out_, Rng& rng, bool withBias)
    : in(in_), out(out_) {
  if (in < 1 || out < 1)
    throw Error("Linear '" + name + "': sizes must be >= 1, got " + std::to_string(in) + " -> " + std::to_string(out));
  float bound = 1.f / std::sqrt(float(in));
  weight = &ps.add(name + ".weight", Shape{out, in});
  rng.fillUniform(weight->value, -bound, bound);
  if (withBias) {
    bias = &ps.add(name + ".bias", Shape{out});
    rng.fillUniform(bias->value, -bound, bound);
  }
}

Var Linear::operator()(Tape& t, Var x) const {
  if (!weight) throw Error("Linear: not initialized");
  return linear(x, t.param(*weight), bias ? t.param(*bias) : Var());
}

ResBlock::ResBlock(ParamStore& ps, const std::string& name, int dim, int hidden, Rng& rng, float slope_)
    : fc1(ps, name + ".fc1", dim, hidden, rng), fc2(ps, name + ".fc2", hidden, dim, rng), slope(slope_) {}

Var ResBlock::operator()(Tape& t, Var x) const {
  Var h = leakyRelu(fc1(t, x), slope);
  return add(x, leakyRelu(fc2(t, h), slope));
}

MLP::MLP(ParamStore& ps, const std::string& name, const std::vector<int>& sizes, Rng& rng, Activation act_,
         float slope_, bool activateLast_)
    : act(act_), slope(slope_), activateLast(activateLast_) {
  if (sizes.size() < 2) throw Error("MLP '" + name + "': needs at least two sizes (in, out)");
  for (size_t i = 0; i + 1 < sizes.size(); ++i)
    layers.emplace_back(ps, name + "." + std::to_string(i), sizes[i], sizes[i + 1], rng);
}

Var MLP::operator()(Tape& t, Var x) const {
  for (size_t i = 0; i < layers.size(); ++i) {
    x = layers[i](t, x);
    if (i + 1 < layers.size() || activateLast) x = activate(x, act, slope);
  }
  return x;
}

PointNetEncoder::PointNetEncoder(ParamStore& ps, const std::string& name, Rng& rng, const std::vector<int>& sizes) {
  if (sizes.size() < 2) throw Error("PointNetEncoder '" + name + "': needs at least two sizes");
  for (size_t i = 0; i + 1 < sizes.size(); ++i)
    convs.emplace_back(ps, name + ".conv" + std::to_string(i + 1), sizes[i], sizes[i + 1], rng);
}

Var PointNetEncoder::operator()(Tape& t, Var x) const {
  if (convs.empty()) throw Error("PointNetEncoder: not initialized");
  const Shape& s = x.shape();
  if (s.rank != 3 || s.d[2] != convs[0].in)
    throw Error("PointNetEncoder: need points [B, N, " + std::to_string(convs[0].in) + "], got " + s.str());
  for (size_t i = 0; i < convs.size(); ++i) {
    x = instanceNorm(convs[i](t, x));
    if (i + 1 < convs.size()) x = relu(x);
  }
  return maxOverPoints(x);
}

LSTM::LSTM(ParamStore& ps, const std::string& name, int in_, int hidden_, Rng& rng, const std::string& sfx)
    : in(in_), hidden(hidden_) {
  if (in < 1 || hidden < 1) throw Error("LSTM '" + name + "': sizes must be >= 1");
  float bound = 1.f / std::sqrt(float(hidden));
  wih = &ps.add(name + ".weight_ih_l0" + sfx, Shape{4 * hidden, in});
  whh = &ps.add(name + ".weight_hh_l0" + sfx, Shape{4 * hidden, hidden});
  bih = &ps.add(name + ".bias_ih_l0" + sfx, Shape{4 * hidden});
  bhh = &ps.add(name + ".bias_hh_l0" + sfx, Shape{4 * hidden});
  for (Parameter* p : {wih, whh, bih, bhh}) rng.fillUniform(p->value, -bound, bound);
}

LstmWeights LSTM::weights(Tape& t) const {
  if (!wih) throw Error("LSTM: not initialized");
  return LstmWeights{t.param(*wih), t.param(*whh), t.param(*bih), t.param(*bhh)};
}

Var LSTM::operator()(Tape& t, Var x, bool reverse) const { return lstm(x, weights(t), reverse); }

BiLSTM::BiLSTM(ParamStore& ps, const std::string& name, int in, int hidden, Rng& rng)
    : fwd(ps, name, in, hidden, rng), bwd(ps, name, in, hidden, rng, "_reverse") {}

Var BiLSTM::operator()(Tape& t, Var x) const { return bilstm(x, fwd.weights(t), bwd.weights(t)); }

}  // namespace lm::nn
