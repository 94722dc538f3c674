// PosePrior amortization-gap probe (the figures of models/README.md on the prior): on every 4th frame
// of the test clips, the mean per-joint rotation error of decode(encode(x)) (the encoder's μ), then
// of decode(z) with z optimized per pose (Adam from μ, rotation-matrix MSE, 300 steps). Not part of
// the build; from the repo root after the native build:
//   g++ -O2 -march=x86-64-v3 -ffp-contract=off -DEIGEN_DONT_VECTORIZE -std=c++17 -I core/include -I/usr/include/eigen3 \
//       scripts/probe_prior_gap.cpp build/liblongmotion_core.a -lpthread -o /tmp/probe_gap
//   /tmp/probe_gap [PRIOR.safetensors]      (env ONLYENC=1: the encoder's error only; data ../shared/data)
#include <cstdio>
#include <cmath>
#include <cstdlib>
#include "longmotion/bvh.h"
#include "longmotion/mannequin.h"
#include "longmotion/mocap_corpus.h"
#include "longmotion/nn/ops.h"
#include "longmotion/nn/optim.h"
#include "longmotion/pose_prior.h"
#include "longmotion/retarget.h"
#include "longmotion/rotations.h"
using namespace lm;
int main(int argc, char** argv) {
  PosePrior pp; pp.load(argc > 1 ? argv[1] : "models/pose_prior.safetensors");
  const BodyModel body = buildMannequin();
  std::vector<Eigen::Matrix<float, kPoseDim, 1>> X;
  for (const auto& c : listMocap("../shared/data")) {
    if (c.split != Split::Test) continue;
    const Motion m = retargetBvh(loadBvh(c.path), body, RetargetOptions{}, nullptr, c.path);
    for (size_t f = 0; f < m.frames.size(); f += 4) X.push_back(m.frames[f].pose);
  }
  const int N = int(X.size());
  nn::Parameter Z; Z.value = nn::Tensor(nn::Shape{N, kPoseLatent});
  nn::Tensor T(nn::Shape{N * 21, 3, 3});
  double e0 = 0;
  for (int i = 0; i < N; ++i) {
    auto z = pp.encodeMean(X[size_t(i)]);
    for (int k = 0; k < kPoseLatent; ++k) Z.value.ptr()[i * kPoseLatent + k] = z[k];
    e0 += meanJointAngle(X[size_t(i)], pp.decodePose(z));
    for (int j = 0; j < 21; ++j) { Mat3 R = rot6dToMatrix<float>(X[size_t(i)].data() + 6 * j); for (int a = 0; a < 3; ++a) for (int b = 0; b < 3; ++b) T.ptr()[(size_t(i) * 21 + j) * 9 + a * 3 + b] = R(a, b); }
  }
  std::printf("N %d encoder: %.3f deg  mean mu^2 %.2f\n", N, e0 / N * 180 / M_PI, Z.value.data.squaredNorm() / N); if (getenv("ONLYENC")) return 0;
  nn::AdamOptions ao; ao.lr = 0.01f; nn::Adam adam({&Z}, ao);
  nn::Tape t;
  for (int it = 0; it < 300; ++it) {
    t.clear();
    nn::Var y = pp.decode(t, t.param(Z));
    nn::Var R = nn::rot6dToMatrix(nn::reshape(y, nn::Shape{N * 21, 6}));
    nn::Var loss = nn::mseLoss(R, t.constant(T));
    adam.zeroGrad(); t.backward(loss); adam.step();
    if (it % 50 == 49) {
      double e = 0;
      for (int i = 0; i < N; ++i) { Eigen::Matrix<float, kPoseLatent, 1> z; for (int k = 0; k < kPoseLatent; ++k) z[k] = Z.value.ptr()[i * kPoseLatent + k]; e += meanJointAngle(X[size_t(i)], pp.decodePose(z)); }
      double zn = Z.value.data.squaredNorm() / N;
      std::printf("it %d: optimized z %.3f deg  mean |z|^2 %.2f\n", it + 1, e / N * 180 / M_PI, zn);
    }
  }
}
