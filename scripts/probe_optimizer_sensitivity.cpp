// Optimizer sensitivity and cost probe for the MotionOptimizer:
// optimizes the default 6 s request's motion (room 7, 0.5,4.63 -> 2.9,1.0, seed 1), then again with
// every frame's root moved by a uniform ±EPS, and prints the largest joint difference, CPU time and
// the optimizer's phase profile. Not part of the build; from the repo root after the native build:
//   g++ -O2 -march=x86-64-v3 -ffp-contract=off -DEIGEN_DONT_VECTORIZE -std=c++17 -I core/include -I/usr/include/eigen3 \
//       scripts/probe_optimizer_sensitivity.cpp build/liblongmotion_core.a -lpthread -o /tmp/probe
//   /tmp/probe REPS [EPS]        (env: MODELS (weights folder, default models) NOCOL NOCONT NOFOOT NOINPUT NOPRIOR HANDS IT1 IT2 LR SAMPLE PART REFRESH PIVOTONCE HIST PROF)
#include "longmotion/synthesizer.h"
#include "longmotion/mannequin.h"
#include "longmotion/room_generator.h"
#include <chrono>
#include <ctime>
#include <cstdio>
#include <cstdlib>
using namespace lm;
static std::vector<Eigen::Matrix<float,55,3,Eigen::RowMajor>> jointsOf(const BodyModel& b, const std::vector<BodyParams>& bs) {
  BodyWorkspace ws = makeWorkspace(b); std::vector<Eigen::Matrix<float,55,3,Eigen::RowMajor>> out;
  for (auto& p : bs) { bodyForward(b, p, ws, ForwardOptions{false}); out.push_back(ws.joints); }
  return out;
}
int main(int argc, char** argv) {
  int reps = argc > 1 ? atoi(argv[1]) : 2;
  float eps = argc > 2 ? atof(argv[2]) : 1e-6f;
  RoomOptions ro; ro.seed = 7;
  GeneratedRoom room = generateRoom(ro);
  PreparedScene ps = prepareScene(room.scene);
  BodyModel body = buildMannequin();
  SynthesisModels models = SynthesisModels::load(getenv("MODELS") ? getenv("MODELS") : "models");
  SynthesisRequest rq; rq.start = {0.5f, 4.63f}; rq.end = {2.9f, 1.0f}; rq.seed = 1; rq.optimize = false;
  SynthesisResult r0 = synthesize(models, ps, body, rq);
  MotionProblem mp; mp.model = &body; mp.prior = models.prior.get(); mp.beta = rq.beta; mp.sdf = &ps.sdf; mp.contacts = &ps.contacts;
  mp.frames = encodeMotionFrames(*models.prior, r0.motion.frames); mp.anchors = r0.subgoalFrames; mp.contactParts = r0.contactParts;
  MotionOptimizerOptions opt = synthesisOptimizerDefaults();
  if (getenv("NOINPUT")) opt.input = 0;
  if (getenv("NOCOL")) for (auto& s : opt.stages) s.collision = 0;
  if (getenv("NOCONT")) for (auto& s : opt.stages) s.contact = 0;
  if (getenv("NOFOOT")) for (auto& s : opt.stages) s.foot = 0;
  if (getenv("NOPRIOR")) opt.prior = 0;
  if (getenv("HANDS")) opt.hands = true;
  if (getenv("IT1")) opt.stages[0].iterations = atoi(getenv("IT1"));
  if (getenv("IT2")) opt.stages[1].iterations = atoi(getenv("IT2"));
  if (getenv("LR")) for (auto& s : opt.stages) s.lr = atof(getenv("LR"));
  if (getenv("SAMPLE")) opt.sampleVertices = atoi(getenv("SAMPLE"));
  if (getenv("PART")) opt.partVertices = atoi(getenv("PART"));
  if (getenv("REFRESH")) opt.contactRefresh = atoi(getenv("REFRESH"));
  if (getenv("PIVOTONCE")) opt.pivotLabelsOnce = atoi(getenv("PIVOTONCE")) != 0;
  auto t0 = std::chrono::steady_clock::now();
  std::clock_t c0 = std::clock();
  MotionOptimizerResult A = optimizeMotion(mp, opt);
  double cpu = double(std::clock() - c0) / CLOCKS_PER_SEC;
  { auto& p = A.profile; std::printf("cpu %.3f s | wall: decoder %.3f body %.3f energies %.3f backward %.3f adam %.3f\n", cpu, p.decoder, p.body, p.energies, p.backward, p.adam); }
  double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  auto JA = jointsOf(body, A.bodies);
  std::printf("frames %zu opt %.3f s  before col %.4f foot %.4f cont %.4f sm %.5f | after col %.4f foot %.4f cont %.4f sm %.5f pen %.4f\n",
    mp.frames.size(), secs, A.before.collision, A.before.foot, A.before.contact, A.before.smooth, A.after.collision, A.after.foot, A.after.contact, A.after.smooth, A.after.penetratingFraction);
  if (getenv("PROF")) { for (int k = 0; k < 4; ++k) optimizeMotion(mp, opt); return 0; }
  for (int rep = 0; rep < reps; ++rep) {
    MotionProblem mq = mp;
    srand(rep + 1);
    for (auto& f : mq.frames) for (int a = 0; a < 3; ++a) f.t[a] += eps * (2.f * rand() / RAND_MAX - 1.f);
    MotionOptimizerResult B = optimizeMotion(mq, opt);
    auto JB = jointsOf(body, B.bodies);
    double mx = 0, mean = 0; int worst = 0;
    int wj = 0;
    for (size_t f = 0; f < JA.size(); ++f) { Eigen::Index r_, c_; double d = (JA[f] - JB[f]).cwiseAbs().maxCoeff(&r_, &c_); mean += d; if (d > mx) mx = d, worst = f, wj = r_; }
    double tmax = 0; for (size_t f = 0; f < JA.size(); ++f) tmax = std::max(tmax, double((A.frames[f].t - B.frames[f].t).cwiseAbs().maxCoeff()));
    std::printf("worst joint %d, max root t diff %.2e\n", wj, tmax);
    if (getenv("HIST")) for (size_t k = 0; k < A.history.size(); k += 1) std::printf("it %zu dE %.2e  col %.2e cont %.2e foot %.2e sm %.2e\n", k, std::abs(A.history[k].total - B.history[k].total), std::abs(A.history[k].collision - B.history[k].collision), std::abs(A.history[k].contact - B.history[k].contact), std::abs(A.history[k].foot - B.history[k].foot), std::abs(A.history[k].smooth - B.history[k].smooth));
    int pivdiff = 0; for (size_t f = 0; f < A.pivot.size(); ++f) pivdiff += A.pivot[f] != B.pivot[f];
    std::printf("rep %d: max joint diff %.2e m (frame %d) mean %.2e  pivot labels differing %d\n", rep, mx, worst, mean / JA.size(), pivdiff);
  }
}
