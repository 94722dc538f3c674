// What the motion-matching representation costs on the realism distance: FID against the captured
// test walks of the captured train walks and turns as retargeted, with the pose through the pose
// prior's latent (what the motion database stores), with β = 0 (the default body), and both. Not
// part of the build; from the repo root after the native build:
//   g++ -O1 -std=c++17 -DTINYGLTF_NO_STB_IMAGE -DTINYGLTF_NO_STB_IMAGE_WRITE -DTINYGLTF_NO_EXTERNAL_IMAGE -DEIGEN_DONT_VECTORIZE \
//       -I core/include -I/usr/include/eigen3 scripts/probe_mm_fid.cpp build/liblongmotion_core.a -lpthread -o /tmp/mmfid
//   /tmp/mmfid ../shared/data models
#include <cstdio>
#include <string>
#include "longmotion/bvh.h"
#include "longmotion/dataset.h"
#include "longmotion/mannequin.h"
#include "longmotion/metrics.h"
#include "longmotion/mocap_corpus.h"
#include "longmotion/pose_prior.h"
#include "longmotion/realism_encoder.h"
#include "longmotion/retarget.h"

using namespace lm;

int main(int argc, char** argv) {
  const std::string data = argc > 1 ? argv[1] : "../shared/data", models = argc > 2 ? argv[2] : "models";
  const BodyModel body = buildMannequin();
  PosePrior prior;
  prior.load(models + "/pose_prior.safetensors");
  RealismEncoder enc;
  enc.load(models + "/realism_encoder.safetensors");
  std::vector<Motion> test, train, latent, beta0, both;
  for (const MocapClipInfo& c : listMocap(data)) {
    if (c.category != "walk" && c.category != "turn") continue;
    if (c.split == Split::Validation) continue;
    Motion m = retargetBvh(loadBvh(c.path), body, RetargetOptions{}, nullptr, c.file);
    if (c.split == Split::Test) {
      if (c.category == "walk") test.push_back(m);
      continue;
    }
    train.push_back(m);
    Motion l = m;
    for (BodyParams& p : l.frames) p.pose = prior.decodePose(prior.encodeMean(p.pose));
    latent.push_back(l);
    Motion b = m, lb = l;
    b.beta.setZero(), lb.beta.setZero();
    for (BodyParams& p : b.frames) p.beta.setZero();
    for (BodyParams& p : lb.frames) p.beta.setZero();
    beta0.push_back(b);
    both.push_back(lb);
  }
  const Eigen::MatrixXd ft = realismFeatures(enc, body, test);
  std::printf("test walks: %zu clips, %ld windows\n", test.size(), long(ft.rows()));
  for (auto [name, set] : {std::pair<const char*, std::vector<Motion>*>{"train walks+turns as retargeted", &train},
                           {"... pose through the latent", &latent}, {"... beta = 0", &beta0}, {"... both", &both}}) {
    const Eigen::MatrixXd f = realismFeatures(enc, body, *set);
    std::printf("%-36s %5ld windows  FID %.3f\n", name, long(f.rows()), frechetDistance(f, ft));
  }
}
