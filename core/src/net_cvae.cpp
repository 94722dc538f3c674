// SubgoalCVAE: a body at a sub-goal from a latent and the scene around it.
// Contract in networks.h.
#include <cmath>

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
}

Var SubgoalCVAE::condition(nn::Tape& t, const SubgoalBatch& b) const {
  std::vector<Var> parts;
  if (cfg_.useScene) parts.push_back(pointnet_(t, t.constant(b.points)));
  if (cfg_.variant == NetVariant::Paper) parts.push_back(nn::slice(t.constant(b.body), 1, 0, 9));  // t + 6D r
  else parts.push_back(t.constant(b.cond));                                                    // x, z, sin h, cos h
  parts.push_back(t.constant(b.beta));
  return nn::leakyRelu(condFc_(t, nn::concat(parts, 1)));
}

void SubgoalCVAE::encode(nn::Tape& t, Var body, Var cond, Var& mu, Var& logvar) const {
  Var h = nn::concat({nn::leakyRelu(encIn_(t, body)), cond}, 1);
  h = enc2_(t, enc1_(t, h));
  mu = encMu_(t, h);
  logvar = encLogvar_(t, h);
}

Var SubgoalCVAE::decode(nn::Tape& t, Var z, Var cond) const {
  Var h = nn::concat({nn::leakyRelu(decIn_(t, z)), cond}, 1);
  return decOut_(t, dec2_(t, dec1_(t, h)));
}

}  // namespace lm
