// Probe: test MPJPE of an average of several RouteNet + PoseNet pairs, against
// each pair alone. Not part of the build.
//   g++ -O2 -march=x86-64-v3 -ffp-contract=off -DEIGEN_DONT_VECTORIZE -std=c++17 -I core/include -I/usr/include/eigen3 \
//     scripts/probe_ensemble.cpp build/liblongmotion_core.a -lpthread -o /tmp/probe_ens
//   /tmp/probe_ens out/dataset.safetensors models/pose_prior.safetensors DIR1 DIR2 [DIR3 ...]
// Each DIR holds route_ours.safetensors + pose_ours.safetensors. Prints MPJPE (mm) per pair and
// for the mean of all pairs' predictions (t, 6D r, latent p, h averaged), all test segments.
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "longmotion/mannequin.h"
#include "longmotion/networks.h"
#include "longmotion/pose_prior.h"
#include "longmotion/training.h"
#include "longmotion/training_data.h"

using namespace lm;

int main(int argc, char** argv) {
  if (argc < 5) { std::fprintf(stderr, "usage: probe_ens DATA PRIOR DIR1 DIR2 [...]\n"); return 2; }
  const TrainingData d = loadTrainingData(argv[1]);
  const BodyModel body = buildMannequin();
  PosePrior prior(1);
  prior.load(argv[2]);
  std::vector<std::unique_ptr<RouteNet>> routes;
  std::vector<std::unique_ptr<PoseNet>> poses;
  for (int a = 3; a < argc; ++a) {
    routes.push_back(loadNetIfExists<RouteNet>(std::string(argv[a]) + "/route_ours.safetensors", "route"));
    poses.push_back(loadNetIfExists<PoseNet>(std::string(argv[a]) + "/pose_ours.safetensors", "pose"));
  }
  const std::vector<int> segs = d.segmentIndices(Split::Test);
  const size_t P = routes.size();
  std::vector<ReconMetrics> single(P);
  ReconMetrics ens;
  for (size_t i = 0; i < segs.size(); i += 32) {
    std::vector<int> part(segs.begin() + i, segs.begin() + std::min(segs.size(), i + 32));
    BatchOptions bo;
    bo.points = routes[0]->config().points;
    SegmentBatch b;
    makeSegmentBatch(d, part, body, bo, nullptr, b);
    nn::Tensor mean;
    for (size_t k = 0; k < P; ++k) {
      const nn::Tensor pred = predictSegments(*routes[k], *poses[k], b);
      accumulateRecon(body, prior, b, pred, single[k]);
      if (k == 0) mean = pred;
      else mean.data += pred.data;
    }
    mean.data *= 1.f / float(P);
    accumulateRecon(body, prior, b, mean, ens);
  }
  for (size_t k = 0; k < P; ++k) {
    finishRecon(single[k]);
    std::printf("%s: MPJPE %.1f mm\n", argv[3 + k], single[k].mpjpeMm);
  }
  finishRecon(ens);
  std::printf("mean of %zu: MPJPE %.1f mm\n", P, ens.mpjpeMm);
}
