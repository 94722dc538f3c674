// longmotion bench nn — forward+backward throughput of the nn runtime next to plain Eigen.
//
// mlp_gflops:      the paper PoseNet head (1120 → 1024 → 3360, LeakyReLU, batch 16) on a
//                  tape, input requiring a gradient (it comes from the bi-LSTM in PoseNet), so one
//                  iteration = 3 × the forward matmul FLOPs (y, dW, dX for both layers).
// pointnet_gflops: PointNetEncoder (3 → 64 → 128 → 256, instance norm, ReLU, max) on 16 × 2048 points;
//                  FLOPs = forward + dW of every layer + dX of layers 2 and 3 (points need no gradient).
// matmul_gflops:   the same six GEMMs as one MLP iteration in plain Eigen (preallocated outputs,
//                  noalias), i.e. the ceiling the MLP is measured against (goal: mlp ≥ 70 %).
// Each figure is the best of several timed repetitions after a warm-up (shared machines are noisy);
// the MLP and its GEMMs are timed alternately, one iteration each, 8 × reps samples, so both
// see the same load.
#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "cli.h"
#include "longmotion/nn/nn.h"

namespace lm::cli {

namespace {

using Clock = std::chrono::steady_clock;

template <class F> double bestSeconds(F&& f, int reps, int itersPerRep) {
  f();  // warm-up (sizes buffers)
  double best = 1e30;
  for (int r = 0; r < reps; ++r) {
    auto t0 = Clock::now();
    for (int i = 0; i < itersPerRep; ++i) f();
    double s = std::chrono::duration<double>(Clock::now() - t0).count() / itersPerRep;
    best = std::min(best, s);
  }
  return best;
}

}  // namespace

int benchNn(const std::vector<std::string>& argv) {
  Args a(argv, {"json", "help"}, {"reps", "seed"}, "bench nn");
  if (a.has("help")) {
    std::printf(
        "usage: longmotion bench nn [--json] [--reps N] [--seed S]\n\n"
        "Forward+backward GFLOP/s of the PoseNet head MLP (1120-1024-3360, batch 16) and of PointNet\n"
        "(16 x 2048 points, 3-64-128-256) on the nn tape, next to the same GEMMs in plain Eigen.\n"
        "  --json     print one JSON object (mlp_gflops, pointnet_gflops, matmul_gflops, ...)\n"
        "  --reps N   timed repetitions, best is reported (default 5)\n"
        "  --seed S   initialization seed (default 1)\n");
    return 0;
  }
  const int reps = a.integer("reps", 5, 1, 1000);
  const uint64_t seed = uint64_t(a.integer("seed", 1, 0, 1 << 30));
  using namespace lm::nn;
  Rng rng(seed);

  // ---------------------------------------------------------------- MLP (PoseNet head)
  const int B = 16, I = 1120, Hd = 1024, O = 3360;
  ParamStore ps;
  MLP head(ps, "head", {I, Hd, O}, rng, Activation::LeakyReLU);
  Tensor x(Shape{B, I}), seedOut(Shape{B, O});
  rng.fillNormal(x);
  rng.fillNormal(seedOut);
  Tape tape;
  auto mlpIter = [&] {
    tape.clear();
    ps.zeroGrad();
    Var in = tape.input(x, true);
    Var y = head(tape, in);
    tape.backward(y, seedOut);
  };
  const double mlpFlops = 3.0 * 2.0 * B * (double(I) * Hd + double(Hd) * O);

  // ---------------------------------------------------------------- the same GEMMs in plain Eigen
  Mat X = x.data, W1 = ps.get("head.0.weight").value.data, W2 = ps.get("head.1.weight").value.data;
  Mat Hm(B, Hd), Y(B, O), dY = seedOut.data, dW2(O, Hd), dH(B, Hd), dW1(Hd, I), dX(B, I);
  auto gemmIter = [&] {
    Hm.noalias() = X * W1.transpose();
    Y.noalias() = Hm * W2.transpose();
    dW2.noalias() = dY.transpose() * Hm;
    dH.noalias() = dY * W2;
    dW1.noalias() = dH.transpose() * X;
    dX.noalias() = dH * W1;
  };
  // Interleave the two so both see the same machine load (shared VMs drift by ±20 %).
  double mlpS = 1e30, gemmS = 1e30;
  mlpIter();
  gemmIter();
  for (int r = 0; r < 8 * reps; ++r) {  // single-iteration samples, best of each
    auto t0 = Clock::now();
    mlpIter();
    auto t1 = Clock::now();
    gemmIter();
    auto t2 = Clock::now();
    mlpS = std::min(mlpS, std::chrono::duration<double>(t1 - t0).count());
    gemmS = std::min(gemmS, std::chrono::duration<double>(t2 - t1).count());
  }

  // square matmul for context
  const int S = 512;
  Mat A = Mat::Random(S, S), Bm = Mat::Random(S, S), C(S, S);
  double sqS = bestSeconds([&] { C.noalias() = A * Bm; }, reps, 4);
  const double sqFlops = 2.0 * S * S * S;

  // ---------------------------------------------------------------- PointNet
  const int PB = 16, N = 2048;
  ParamStore pps;
  PointNetEncoder pn(pps, "pointnet", rng, {3, 64, 128, 256});
  Tensor pts(Shape{PB, N, 3}), pseed(Shape{PB, 256});
  rng.fillUniform(pts, -1, 1);
  rng.fillNormal(pseed);
  Tape ptape;
  auto pnIter = [&] {
    ptape.clear();
    pps.zeroGrad();
    Var f = pn(ptape, ptape.constant(pts));
    ptape.backward(f, pseed);
  };
  const double rowsP = double(PB) * N;
  const double pnFwd = 2.0 * rowsP * (3.0 * 64 + 64.0 * 128 + 128.0 * 256);
  const double pnFlops = 2.0 * pnFwd + 2.0 * rowsP * (64.0 * 128 + 128.0 * 256);
  double pnS = bestSeconds(pnIter, std::max(1, reps / 2), 1);

  const double mlpG = mlpFlops / mlpS * 1e-9, gemmG = mlpFlops / gemmS * 1e-9, pnG = pnFlops / pnS * 1e-9;
  if (a.has("json")) {
    nlohmann::json j = {
        {"mlp_gflops", mlpG},
        {"pointnet_gflops", pnG},
        {"matmul_gflops", gemmG},
        {"mlp_vs_matmul", mlpG / gemmG},
        {"matmul_square512_gflops", sqFlops / sqS * 1e-9},
        {"mlp_ms", mlpS * 1e3},
        {"matmul_ms", gemmS * 1e3},
        {"pointnet_ms", pnS * 1e3},
        {"mlp", "1120-1024-3360 LeakyReLU, batch 16, fwd+bwd incl. input grad"},
        {"pointnet", "3-64-128-256 instance norm, batch 16 x 2048 points, fwd+bwd"},
        {"matmul", "the MLP's 6 GEMMs in plain Eigen (same shapes)"},
        {"reps", reps},
    };
    std::printf("%s\n", j.dump().c_str());
  } else {
    std::printf("nn forward+backward (best of %d)\n", reps);
    std::printf("  MLP 1120-1024-3360, batch 16:       %8.2f ms  %7.2f GFLOP/s\n", mlpS * 1e3, mlpG);
    std::printf("  same GEMMs, plain Eigen:           %8.2f ms  %7.2f GFLOP/s  (MLP at %.0f %%)\n", gemmS * 1e3, gemmG,
                100.0 * mlpG / gemmG);
    std::printf("  PointNet 16 x 2048 pts, 3-64-128-256: %6.2f ms  %7.2f GFLOP/s\n", pnS * 1e3, pnG);
    std::printf("  square matmul 512^3, plain Eigen:     %6.2f ms  %7.2f GFLOP/s\n", sqS * 1e3, sqFlops / sqS * 1e-9);
  }
  return 0;
}

}  // namespace lm::cli
