// longmotion nn — layers. A layer creates its parameters in a ParamStore under "<name>.<part>"
// (PyTorch state_dict names) with PyTorch's default initialization drawn from an explicit Rng,
// keeps pointers to them, and applies itself on a tape: `Var y = layer(tape, x)`.
// Layers are cheap value objects; copying one shares the parameters.
#pragma once
#include <string>
#include <vector>

#include "longmotion/nn/ops.h"

namespace lm::nn {

enum class Activation { None, ReLU, LeakyReLU, Tanh };
/// Applies the activation (slope only for LeakyReLU).
Var activate(Var x, Activation a, float slope = 0.01f);

/// y = x Wᵀ + b over the last axis. Parameters "<name>.weight" [out, in], "<name>.bias" [out];
/// both U(−1/√in, 1/√in) (PyTorch nn.Linear default).
struct Linear {
  Parameter* weight = nullptr;
  Parameter* bias = nullptr;
  int in = 0, out = 0;
  Linear() = default;
  Linear(ParamStore& ps, const std::string& name, int in, int out, Rng& rng, bool withBias = true);
  Var operator()(Tape& t, Var x) const;
};

/// Residual block: y = x + act(fc2(act(fc1(x)))), act = LeakyReLU(slope).
/// "<name>.fc1" [hidden, dim], "<name>.fc2" [dim, hidden].
struct ResBlock {
  Linear fc1, fc2;
  float slope = 0.01f;
  ResBlock() = default;
  ResBlock(ParamStore& ps, const std::string& name, int dim, int hidden, Rng& rng, float slope = 0.01f);
  Var operator()(Tape& t, Var x) const;
};

/// Stack of Linear layers sizes[0] → sizes[1] → … with the activation between them (and after
/// the last one only if activateLast). Layers are "<name>.<i>" for i = 0, 1, ….
struct MLP {
  std::vector<Linear> layers;
  Activation act = Activation::LeakyReLU;
  float slope = 0.01f;
  bool activateLast = false;
  MLP() = default;
  /// Throws lm::Error if fewer than two sizes or a size < 1.
  MLP(ParamStore& ps, const std::string& name, const std::vector<int>& sizes, Rng& rng,
      Activation act = Activation::LeakyReLU, float slope = 0.01f, bool activateLast = false);
  Var operator()(Tape& t, Var x) const;
};

/// PointNet encoder: shared per-point layers ("1×1 conv") sizes[0] → … → sizes.back()
/// (default 3 → 64 → 128 → 256), instance norm without affine after each, ReLU after all but the
/// last, then max over points. x [B, N, sizes[0]] → [B, sizes.back()]. Layers "<name>.conv<k>"
/// (k = 1, 2, …), weights stored [out, in] (a PyTorch Conv1d weight [out, in, 1] squeezed).
struct PointNetEncoder {
  std::vector<Linear> convs;
  PointNetEncoder() = default;
  PointNetEncoder(ParamStore& ps, const std::string& name, Rng& rng, const std::vector<int>& sizes = {3, 64, 128, 256});
  Var operator()(Tape& t, Var points) const;
};

/// One-direction single-layer LSTM parameters, PyTorch names "<name>.weight_ih_l0<suffix>" [4H, I],
/// "weight_hh_l0<suffix>" [4H, H], "bias_ih_l0<suffix>", "bias_hh_l0<suffix>" [4H]; all
/// U(−1/√H, 1/√H) (PyTorch nn.LSTM default).
struct LSTM {
  Parameter *wih = nullptr, *whh = nullptr, *bih = nullptr, *bhh = nullptr;
  int in = 0, hidden = 0;
  LSTM() = default;
  LSTM(ParamStore& ps, const std::string& name, int in, int hidden, Rng& rng, const std::string& suffix = "");
  LstmWeights weights(Tape& t) const;
  /// x [B, T, in] → [B, T, hidden].
  Var operator()(Tape& t, Var x, bool reverse = false) const;
};

/// Bidirectional single-layer LSTM (PyTorch nn.LSTM(in, hidden, bidirectional=True,
/// batch_first=True) names: forward "<name>.*_l0", reverse "<name>.*_l0_reverse").
/// x [B, T, in] → [B, T, 2·hidden] (forward features first).
struct BiLSTM {
  LSTM fwd, bwd;
  BiLSTM() = default;
  BiLSTM(ParamStore& ps, const std::string& name, int in, int hidden, Rng& rng);
  Var operator()(Tape& t, Var x) const;
};

}  // namespace lm::nn
