// longmotion nn — Adam, gradient clipping, schedules.
#include <cmath>

#include "longmotion/nn/optim.h"
#include "longmotion/portable_math.h"

namespace lm::nn {

Adam::Adam(std::vector<Parameter*> params, AdamOptions opt) : params_(std::move(params)), opt_(opt), baseLr_(opt.lr) {
  if (!(opt.lr >= 0.f)) throw Error("Adam: lr must be >= 0");
  if (!(opt.beta1 >= 0.f && opt.beta1 < 1.f) || !(opt.beta2 >= 0.f && opt.beta2 < 1.f))
    throw Error("Adam: betas must be in [0, 1)");
  if (!(opt.eps >= 0.f) || !(opt.weightDecay >= 0.f)) throw Error("Adam: eps and weight decay must be >= 0");
  for (Parameter* p : params_) {
    if (!p) throw Error("Adam: null parameter");
    m_.push_back(Mat::Zero(p->value.data.rows(), p->value.data.cols()));
    v_.push_back(Mat::Zero(p->value.data.rows(), p->value.data.cols()));
  }
}

void Adam::step() {
  ++t_;
  if (schedule) opt_.lr = schedule(t_, baseLr_);
  const float b1 = opt_.beta1, b2 = opt_.beta2, lr = opt_.lr, wd = opt_.weightDecay;
  const float bc1 = 1.f - float(pm::powInt(double(b1), t_));
  const float bc2 = 1.f - float(pm::powInt(double(b2), t_));
  const float stepSize = lr / bc1, sqrtBc2 = std::sqrt(bc2);
  for (size_t k = 0; k < params_.size(); ++k) {
    Parameter& p = *params_[k];
    if (!p.trainable) continue;
    if (p.grad.shape != p.value.shape || m_[k].size() != p.value.data.size())
      throw Error("Adam: parameter '" + p.name + "' changed shape or has no gradient of shape " + p.value.shape.str());
    auto x = p.value.data.array();
    auto g = p.grad.data.array();
    auto m = m_[k].array();
    auto v = v_[k].array();
    if (opt_.decoupled && wd > 0.f) x *= (1.f - lr * wd);
    if (!opt_.decoupled && wd > 0.f) {
      m = b1 * m + (1.f - b1) * (g + wd * x);
      v = b2 * v + (1.f - b2) * (g + wd * x).square();
    } else {
      m = b1 * m + (1.f - b1) * g;
      v = b2 * v + (1.f - b2) * g.square();
    }
    x -= stepSize * m / (v.sqrt() / sqrtBc2 + opt_.eps);
  }
}

void Adam::zeroGrad() {
  for (Parameter* p : params_) p->grad.data.setZero();
}

float clipGradNorm(const std::vector<Parameter*>& params, float maxNorm) {
  double s = 0;
  for (const Parameter* p : params) s += p->grad.data.cast<double>().squaredNorm();
  float norm = float(std::sqrt(s));
  float coef = maxNorm / (norm + 1e-6f);
  if (coef < 1.f)
    for (Parameter* p : params) p->grad.data *= coef;
  return norm;
}

void clipGradValue(const std::vector<Parameter*>& params, float maxValue) {
  for (Parameter* p : params) p->grad.data = p->grad.data.cwiseMax(-maxValue).cwiseMin(maxValue);
}

std::function<float(int, float)> stepDecay(int every, float gamma) {
  if (every < 1) throw Error("stepDecay: everySteps must be >= 1");
  return [every, gamma](int t, float lr) { return lr * float(std::pow(double(gamma), (t - 1) / every)); };
}

std::function<float(int, float)> cosineDecay(int total, float minLr) {
  if (total < 1) throw Error("cosineDecay: totalSteps must be >= 1");
  return [total, minLr](int t, float lr) {
    double u = std::min(1.0, double(t) / total);
    return float(minLr + 0.5 * (lr - minLr) * (1.0 + std::cos(3.141592653589793 * u)));
  };
}

std::function<float(int, float)> linearWarmup(int warm) {
  if (warm < 1) throw Error("linearWarmup: warmupSteps must be >= 1");
  return [warm](int t, float lr) { return lr * std::min(1.f, float(t) / float(warm)); };
}

}  // namespace lm::nn
