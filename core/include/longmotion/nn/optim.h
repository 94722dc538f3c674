// longmotion nn — Adam (PyTorch torch.optim.Adam / AdamW semantics), gradient clipping,
// learning-rate schedules.
#pragma once
#include <functional>
#include <vector>

#include "longmotion/nn/params.h"

namespace lm::nn {

struct AdamOptions {
  float lr = 1e-3f;
  float beta1 = 0.9f;
  float beta2 = 0.999f;
  float eps = 1e-8f;
  float weightDecay = 0.f;  ///< 0 = none
  bool decoupled = false;   ///< false: L2 added to the gradient (Adam); true: AdamW decay p -= lr·wd·p
};

/// Adam over a fixed set of parameters. step() for step count t = 1, 2, …:
///   g = grad (+ wd·p unless decoupled);  m = β1 m + (1−β1) g;  v = β2 v + (1−β2) g²
///   p -= lr/(1−β1ᵗ) · m / (√v / √(1−β2ᵗ) + eps)        (exactly PyTorch's update)
/// Parameters with trainable = false are skipped. The gradient is read, not cleared: call
/// zeroGrad() (or ParamStore::zeroGrad) before the next backward.
class Adam {
 public:
  Adam(std::vector<Parameter*> params, AdamOptions opt = {});
  Adam(ParamStore& ps, AdamOptions opt = {}) : Adam(ps.all(), opt) {}

  /// One update. If a schedule is set, lr = schedule(t, baseLr) first (t = the step about to be taken).
  void step();
  void zeroGrad();
  float lr() const { return opt_.lr; }
  void setLr(float lr) { opt_.lr = lr; }
  float baseLr() const { return baseLr_; }
  int stepCount() const { return t_; }
  /// Learning-rate schedule hook: (step t ≥ 1, base lr) → lr for that step. Empty = constant.
  std::function<float(int, float)> schedule;
  const std::vector<Parameter*>& params() const { return params_; }
  /// Optimizer state (first / second moments per parameter, step count) for checkpoints.
  std::vector<Mat>& firstMoments() { return m_; }
  std::vector<Mat>& secondMoments() { return v_; }
  void setStepCount(int t) { t_ = t; }

 private:
  std::vector<Parameter*> params_;
  std::vector<Mat> m_, v_;
  AdamOptions opt_;
  float baseLr_;
  int t_ = 0;
};

/// Scales all gradients so their global L2 norm is at most maxNorm (PyTorch clip_grad_norm_:
/// factor maxNorm / (norm + 1e-6) when below 1). Returns the norm before clipping.
float clipGradNorm(const std::vector<Parameter*>& params, float maxNorm);
/// Clamps every gradient element to [−maxValue, maxValue].
void clipGradValue(const std::vector<Parameter*>& params, float maxValue);

/// Ready-made schedules for Adam::schedule.
std::function<float(int, float)> stepDecay(int everySteps, float gamma);     ///< lr·γ^⌊(t−1)/every⌋
std::function<float(int, float)> cosineDecay(int totalSteps, float minLr);   ///< cosine to minLr at totalSteps
std::function<float(int, float)> linearWarmup(int warmupSteps);               ///< lr·min(1, t/warmup)

}  // namespace lm::nn
