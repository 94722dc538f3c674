// SubgoalCVAE: a body at a sub-goal from a latent and the scene around it (design §1 step 1, §9).
// Contract in networks.h.
#include <cmath>
#include <string>

#include "longmotion/networks.h"
#include "longmotion/nn/ops.h"

namespace lm {

using nn::Var;

namespace {
// The paper's residual blocks are 1024 wide; ours keep the width and halve the hidden layer
// (the committed weights stay within the size budget; measured no worse, see models/README.md).
int hiddenOf(const NetConfig& c) { return c.variant == NetVariant::Paper ? 1024 : 4 * c.channels; }
int condInputs(const NetConfig& c) { return (c.useScene ? 256 : 0) + (c.variant == NetVariant::Paper ? 9 : kCvaeCondDim) + kBetas; }
}  // namespace

SubgoalCVAE::SubgoalCVAE(const NetConfig& c, uint64_t seed) : cfg_(c) {
  nn::Rng rng(seed);
  if (c.useScene) pointnet_ = nn::PointNetEncoder(ps_, "cvae.pointnet", rng);
  condFc_ = nn::Linear(ps_, "cvae.cond", condInputs(c), 512, rng);
  encIn_ = nn::Linear(ps_, "cvae.enc_in", kBodyVec, 512, rng);
  enc1_ = nn::ResBlock(ps_, "cvae.enc1", 1024, hiddenOf(c), rng);
  enc2_ = nn::ResBlock(ps_, "cvae.enc2", 1024, hiddenOf(c), rng);
  encMu_ = nn::Linear(ps_, "cvae.mu", 1024, kPoseLatent, rng);
  encLogvar_ = nn::Linear(ps_, "cvae.logvar", 1024, kPoseLatent, rng);
  decIn_ = nn::Linear(ps_, "cvae.dec_in", kPoseLatent, 512, rng);
  dec1_ = nn::ResBlock(ps_, "cvae.dec1", 1024, hiddenOf(c), rng);
  dec2_ = nn::ResBlock(ps_, "cvae.dec2", 1024, hiddenOf(c), rng);
  decOut_ = nn::Linear(ps_, "cvae.dec_out", 1024, kBodyVec, rng);
  if (learnedPrior()) {
    priorMu_ = nn::Linear(ps_, "cvae.prior_mu", 512, kPoseLatent, rng);
    priorLogvar_ = nn::Linear(ps_, "cvae.prior_logvar", 512, kPoseLatent, rng);
  }
}

void SubgoalCVAE::prior(nn::Tape& t, Var cond, Var& mu, Var& logvar) const {
  if (!learnedPrior()) {
    const nn::Tensor z = nn::Tensor::zeros(nn::Shape{cond.value().shape[0], kPoseLatent});
    mu = t.constant(z), logvar = t.constant(z);
    return;
  }
  mu = priorMu_(t, cond);
  logvar = priorLogvar_(t, cond);
}

Var SubgoalCVAE::sampleLatent(nn::Tape& t, Var cond, const nn::Tensor& eps) const {
  if (!learnedPrior()) return t.constant(eps);
  Var mu, logvar;
  prior(t, cond, mu, logvar);
  return mu + nn::mul(nn::exp(nn::scale(logvar, 0.5f)), t.constant(eps));
}

Var SubgoalCVAE::condition(nn::Tape& t, const SubgoalBatch& b) const {
  std::vector<Var> parts;
  if (cfg_.useScene) parts.push_back(pointnet_(t, t.constant(b.points)));
  if (cfg_.variant == NetVariant::Paper) parts.push_back(nn::slice(t.constant(b.body), 1, 0, 9));  // t + 6D r
  else parts.push_back(t.constant(b.cond));                                                    // x, z, sin h, cos h
  parts.push_back(t.constant(b.beta));
  return nn::leakyRelu(condFc_(t, nn::concat(parts, 1)));
}

namespace {
// [B, 65] constant with support[b] in column 1 (t_y), or an invalid Var when there is nothing to add.
Var supportOffset(nn::Tape& t, const NetConfig& c, const nn::Tensor& support, int B, float sign) {
  if (c.variant == NetVariant::Paper || support.shape.rank == 0) return Var();
  if (support.numel() != B)
    throw Error("SubgoalCVAE: support has " + std::to_string(support.numel()) + " rows, the batch " + std::to_string(B));
  nn::Tensor o = nn::Tensor::zeros(nn::Shape{B, kBodyVec});
  for (int b = 0; b < B; ++b) o.ptr()[size_t(b) * kBodyVec + 1] = sign * support.ptr()[b];
  return t.constant(o);
}
}  // namespace

void SubgoalCVAE::encode(nn::Tape& t, Var body, Var cond, const nn::Tensor& support, Var& mu, Var& logvar) const {
  if (Var off = supportOffset(t, cfg_, support, body.value().shape[0], -1.f); off.valid()) body = body + off;
  Var h = nn::concat({nn::leakyRelu(encIn_(t, body)), cond}, 1);
  h = enc2_(t, enc1_(t, h));
  mu = encMu_(t, h);
  logvar = encLogvar_(t, h);
}

Var SubgoalCVAE::decode(nn::Tape& t, Var z, Var cond, const nn::Tensor& support) const {
  Var h = nn::concat({nn::leakyRelu(decIn_(t, z)), cond}, 1);
  Var y = decOut_(t, dec2_(t, dec1_(t, h)));
  if (Var off = supportOffset(t, cfg_, support, y.value().shape[0], 1.f); off.valid()) y = y + off;
  return y;
}

}  // namespace lm
