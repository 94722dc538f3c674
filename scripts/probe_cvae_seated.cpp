// Seated sub-goals probe (the CVAE figures of models/README.md, "Measured and not committed"):
// for the seated sub-goals of the training and test splits, decodes the SubgoalCVAE three ways —
// z = 0 (the prior mean), z ~ N(0, I), and z = the encoder's μ of the ground-truth body (the
// posterior) — and prints the mean height of the lowest gluteus vertex above the seat top and the
// mean pelvis t_y, next to the ground truth's. Not part of the build; from the repo root:
//   g++ -O1 -march=x86-64-v3 -ffp-contract=off -DEIGEN_DONT_VECTORIZE -std=c++17 -I core/include -I/usr/include/eigen3 \
//       scripts/probe_cvae_seated.cpp build/liblongmotion_core.a -lpthread -o /tmp/probe_cvae
//   /tmp/probe_cvae DATASET MODELS_DIR   (the dataset built on MODELS_DIR/pose_prior.safetensors)
#include <algorithm>
#include <cstdio>
#include <string>

#include "longmotion/box_sdf.h"
#include "longmotion/mannequin.h"
#include "longmotion/training.h"
using namespace lm;

int main(int argc, char** argv) {
  if (argc < 3) { std::fprintf(stderr, "usage: probe_cvae DATASET MODELS_DIR\n"); return 2; }
  const std::string dir = argv[2];
  const TrainingData d = loadTrainingData(argv[1]);
  const BodyModel body = buildMannequin();
  PosePrior prior(1);
  prior.load(dir + "/pose_prior.safetensors");
  auto net = loadNetIfExists<SubgoalCVAE>(dir + "/cvae_ours.safetensors", "cvae");
  if (!net) { std::fprintf(stderr, "%s/cvae_ours.safetensors: missing\n", dir.c_str()); return 1; }
  BodyWorkspace ws = makeWorkspace(body);
  const auto& glute = body.contactParts.at("gluteus");
  for (Split sp : {Split::Train, Split::Test}) {
    std::vector<int> idx;
    for (int i : d.subgoalIndices(sp))
      if (d.subgoals[size_t(i)].state == BodyState::Seated) idx.push_back(i);
    if (idx.empty()) continue;
    SubgoalBatch b;
    BatchOptions bo;
    bo.points = net->config().points;
    makeSubgoalBatch(d, idx, body, bo, nullptr, b);
    nn::Rng rng(3);
    for (int mode = 0; mode < 3; ++mode) {
      nn::Tensor y;
      if (mode == 2) {
        nn::Tape t;
        nn::Var c = net->condition(t, b), mu, lv;
        net->encode(t, t.constant(b.body), c, mu, lv);
        y = net->decode(t, mu, c).value();
      } else {
        y = sampleSubgoals(*net, b, mode == 0 ? nullptr : &rng);
      }
      double above = 0, aboveGt = 0, ty = 0, tyGt = 0;
      for (int s = 0; s < b.size(); ++s) {
        const float* cd = b.cond.ptr() + size_t(s) * kCvaeCondDim;  // the pelvis floor point
        const float top = nearestSeatTop(b.boxes[size_t(s)], cd[0], cd[1]);
        const auto beta = Eigen::Map<const Eigen::Matrix<float, kBetas, 1>>(b.beta.ptr() + size_t(s) * kBetas);
        auto lowest = [&](const float* v) {
          bodyForward(body, bodyParamsOf(v, prior, beta), ws, ForwardOptions{true});
          float low = 1e9f;
          for (int q : glute) low = std::min(low, ws.vertices(q, 1));
          return low;
        };
        above += lowest(y.ptr() + size_t(s) * kBodyVec) - top;
        aboveGt += lowest(b.body.ptr() + size_t(s) * kBodyVec) - top;
        ty += y.ptr()[size_t(s) * kBodyVec + 1], tyGt += b.body.ptr()[size_t(s) * kBodyVec + 1];
      }
      const double n = b.size();
      std::printf("%-5s %-9s n %3d  lowest gluteus above the seat top: %.3f m (truth %.3f)  pelvis t_y %.3f m (truth %.3f)\n",
                  sp == Split::Train ? "train" : "test", mode == 0 ? "z=0" : mode == 1 ? "z~N(0,I)" : "posterior", b.size(),
                  above / n, aboveGt / n, ty / n, tyGt / n);
    }
  }
  return 0;
}
