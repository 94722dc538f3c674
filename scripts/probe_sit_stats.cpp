// Seated-phase statistics of captured sit clips (BVH) or synthesized motions (motion JSON, its
// last 40 frames): frames whose pelvis is below 75 % of the clip's highest; knee interior angle,
// trunk lean (pelvis → neck against vertical; negative = forward), wrist height above the pelvis,
// ankle / toe / wrist speeds (the figures of docs/decisions.md). Not part of the build; from the
// repo root after the native build:
//   g++ -O1 -std=c++17 -DTINYGLTF_NO_STB_IMAGE -DTINYGLTF_NO_STB_IMAGE_WRITE -DTINYGLTF_NO_EXTERNAL_IMAGE -DEIGEN_DONT_VECTORIZE \
//       -I core/include -I/usr/include/eigen3 scripts/probe_sit_stats.cpp build/liblongmotion_core.a -lpthread -o /tmp/sitstats
//   /tmp/sitstats ../shared/data/mocap/cmu/mb_friendly/75_17.bvh out/motion.json ...
#include <cstdio>
#include <cmath>
#include <algorithm>
#include "longmotion/bvh.h"
#include "longmotion/mannequin.h"
#include "longmotion/retarget.h"
#include "longmotion/metrics.h"
#include "longmotion/motion_export.h"
using namespace lm;
static void stats(const char* name, const BodyModel& model, const Motion& m, int from) {
  PosedMotion pm = poseMotion(model, m, false);
  float maxH = 0; for (auto& j : pm.joints) maxH = std::max(maxH, j(0,1));
  std::vector<float> knee, lean, wristRel, vmax; float vpk = 0;
  for (int f = from; f < (int)pm.joints.size(); ++f) {
    auto& J = pm.joints[f];
    if (J(0,1) > 0.75f*maxH) continue;
    if (f > 0) for (int jj : {7,8,10,11,20,21}) { float v = (pm.joints[f].row(jj) - pm.joints[f-1].row(jj)).norm() * m.fps; vmax.push_back(v); vpk = std::max(vpk, v); }
    for (int k = 0; k < 2; ++k) {
      Vec3 a = J.row(1+k).transpose(), b = J.row(4+k).transpose(), c = J.row(7+k).transpose();
      float cs = (a-b).normalized().dot((c-b).normalized()); knee.push_back(std::acos(cs)*57.3f);
      wristRel.push_back(J(20+k,1) - J(0,1));
    }
    Vec3 up = (J.row(12) - J.row(0)).transpose(); Vec3 side = (J.row(1) - J.row(2)).transpose(); Vec3 fwd = side.cross(Vec3::UnitY()).normalized();
    float l = std::atan2(-up.dot(fwd), up.y()) * 57.3f; lean.push_back(l);
  }
  auto q = [](std::vector<float> v, double p){ if (v.empty()) return (double)NAN; std::sort(v.begin(), v.end()); return (double)v[size_t(p*(v.size()-1))]; };
  std::printf("%-40s seated frames %zu | knee p5 %.0f p50 %.0f p95 %.0f | lean p5 %.0f p50 %.0f p95 %.0f | wrist-pelvis p50 %.2f | limb speed p95 %.2f max %.2f\n", name, lean.size(), q(knee,.05), q(knee,.5), q(knee,.95), q(lean,.05), q(lean,.5), q(lean,.95), q(wristRel,.5), q(vmax,.95), vpk);
}
int main(int argc, char** argv) {
  const BodyModel model = buildMannequin();
  for (int c = 1; c < argc; ++c) {
    std::string p = argv[c];
    if (p.size() > 5 && p.substr(p.size()-5) == ".json") { MotionDocument d = readMotionJson(p); stats(argv[c], model, d.motion, std::max(0, d.motion.numFrames()-40)); continue; }
    RetargetOptions o; RetargetReport rep; Motion m = retargetBvh(loadBvh(p), model, o, &rep, p); stats(argv[c], model, m, 0);
  }
}
