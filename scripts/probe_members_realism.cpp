// Realism of the committed ours RouteNet + PoseNet ensemble by member subset: every walk case of
// `longmotion eval realism` (the Drake / Kenney rooms + 2 generated rooms, 3 walks per length),
// synthesized w/ opt (optimizer + foot lock) with the first K pairs or a given subset, and the
// learned realism distance against the captured test walks (the figures of docs/decisions.md).
// Not part of the build; from the repo root after the native build:
//   g++ -O2 -march=x86-64-v3 -ffp-contract=off -DEIGEN_DONT_VECTORIZE -DTINYGLTF_NO_STB_IMAGE -DTINYGLTF_NO_STB_IMAGE_WRITE \
//       -DTINYGLTF_NO_EXTERNAL_IMAGE -std=c++17 -I core/include -I/usr/include/eigen3 scripts/probe_members_realism.cpp \
//       build/liblongmotion_core.a -lpthread -o /tmp/probe_members && /tmp/probe_members
#include <cstdio>
#include <cstdlib>
#include "longmotion/eval_realism.h"
#include "longmotion/eval_cases.h"
#include "longmotion/eval_synthesis.h"
#include "longmotion/mannequin.h"
#include "longmotion/mocap_corpus.h"
#include "longmotion/realism_encoder.h"
using namespace lm;
int main(int argc, char** argv) {
  const BodyModel body = buildMannequin();
  EvalModels em = EvalModels::load("models");
  RealismEncoder enc; enc.load("models/realism_encoder.safetensors");
  std::map<std::string, std::string> category;
  std::string mocap = "../shared/data";
  for (const MocapClipInfo& c : listMocap(mocap)) category[c.file] = c.category;
  std::vector<std::vector<Points>> tw, trw;
  for (auto& c : capturedJoints(mocap, Split::Test, body, false)) if (category[c.file] == "walk") tw.push_back(c.joints);
  const Eigen::MatrixXd ref = realismFeatures(enc, tw, 30.f);
  std::vector<EvalScene> scenes = loadEvalScenes("../shared/data/scenes/rooms", 2, 1001, {});
  std::vector<EvalCase> cases = selectEvalCases(makeEvalCases(scenes, 3, 1), {1, 2, 3}, 0);
  std::vector<EvalCase> walks; for (auto& c : cases) if (std::string(evalCaseKind(c)) == "walk") walks.push_back(c);
  std::printf("%zu walk cases\n", walks.size());
  auto routes = em.sm.routeMembers(); auto poses = em.sm.poseMembers();
  std::vector<std::vector<int>> subsets = {{0,1,2,3,4,5,6,7}, {0}, {4}, {0,1}, {0,1,2,3}, {4,5,6,7}};
  for (auto& sub : subsets) {
    std::vector<const RouteNet*> r; std::vector<const PoseNet*> p;
    for (int k : sub) r.push_back(routes[k]), p.push_back(poses[k]);
    EvalMethod m{"ours", "ours", true, segmentsRoutePose(r, p, "Ours")};
    std::vector<RealismRow> rows = synthesizedRealismRows(em.sm, {m}, scenes, walks, body, {{"opt", "w/ opt", true, true}}, 2);
    RealismTable t = makeRealismTable(rows);
    for (auto& row : t.rows) {
      Eigen::MatrixXd f = realismFeatures(enc, row.joints, 30.f);
      double fid = frechetDistance(f, ref);
      std::printf("members");
      for (int k : sub) std::printf(" %d", k);
      const GaitAverage& g = row.gait;
      std::printf(": n %d fid %.1f | %s\n", g.motions, fid, row.name.c_str());
    }
    std::string md = t.markdown(); std::printf("%s\n", md.c_str());
  }
}
