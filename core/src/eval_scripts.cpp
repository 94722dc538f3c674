// Script cases and their scores. Contract in eval_scripts.h.
#include "longmotion/eval_scripts.h"

#include <chrono>
#include <cmath>
#include <random>
#include <sstream>

#include "longmotion/foot_contact.h"
#include "longmotion/gait_metrics.h"
#include "longmotion/metrics.h"

namespace lm {

namespace {

std::string num(float v) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(2);
  s << v;
  return s.str();
}

}  // namespace

std::vector<ScriptCase> makeScriptCases(const std::vector<EvalScene>& scenes, int perScene, std::uint64_t seed) {
  std::vector<ScriptCase> out;
  for (size_t si = 0; si < scenes.size(); ++si) {
    const PreparedScene& ps = scenes[si].ps;
    std::vector<std::pair<Eigen::Vector2f, SitTarget>> seats;  // seat centre (nearest-seat query), target
    for (const SceneObject& o : ps.scene.objects)
      for (const Affordance& a : o.affordances) {
        if (a.kind != Affordance::Kind::Seat) continue;
        const Eigen::Vector2f c(a.center.x(), a.center.z());
        if (nearestSeat(ps.scene, c) != &a) continue;
        try {
          const SitTarget t = sitTarget(a, ps.walk);
          const int i = int((t.approach.x() - ps.walk.x0()) / ps.walk.cell()), k = int((t.approach.y() - ps.walk.z0()) / ps.walk.cell());
          if (ps.walk.walkable(i, k) && ps.walk.component(i, k) == 0) seats.push_back({c, t});
        } catch (const Error&) {
        }
      }
    if (seats.size() < 2) continue;
    std::mt19937_64 rng(seed * 1000003ull + si);
    for (int n = 0; n < perScene; ++n) {
      const size_t a = size_t(rng() % seats.size());
      const size_t b = (a + 1 + size_t(rng() % (seats.size() - 1))) % seats.size();
      Eigen::Vector2f start, mid;
      bool found = false;
      for (int tries = 0; tries < 200 && !found; ++tries) {
        if (!randomWalkablePoint(ps.walk, rng, start) || !randomWalkablePoint(ps.walk, rng, mid)) break;
        found = (mid - seats[a].second.approach).norm() > 1.f && (mid - seats[b].second.approach).norm() > 1.f;
      }
      if (!found) continue;
      ScriptCase c;
      c.scene = int(si);
      c.seed = seed + out.size();
      c.start = start;
      c.steps = {{EndAction::Sit, seats[a].first, 2.f}, {EndAction::Walk, mid, 3.f}, {EndAction::Sit, seats[b].first, 1.f}};
      c.text = "sit@" + num(seats[a].first.x()) + "," + num(seats[a].first.y()) + ":2; walk@" + num(mid.x()) + "," + num(mid.y()) +
               "; sit@" + num(seats[b].first.x()) + "," + num(seats[b].first.y()) + ":1";
      c.label = scenes[si].name + " script #" + std::to_string(n + 1);
      out.push_back(c);
    }
  }
  return out;
}

ScriptRun runScriptCase(const SynthesisModels& models, const EvalScene& scene, const BodyModel& body, const ScriptCase& c) {
  ScriptRun r;
  SynthesisRequest rq;
  rq.start = c.start;
  rq.steps = c.steps;
  rq.seed = c.seed;
  const auto t0 = std::chrono::steady_clock::now();
  try {
    const SynthesisResult res = synthesize(models, scene.ps, body, rq);
    const SynthesisScores sc = scoreSynthesis(body, scene.ps, rq, res);
    r.ok = true;
    for (const auto& s : sc.steps) r.stepSuccess.push_back(s.success);
    r.nonCollision = sc.nonCollision;
    r.seconds = res.motion.seconds();
    const PosedMotion pm = poseMotion(body, res.motion, false);
    for (size_t f = 1; f < pm.joints.size(); ++f)
      r.maxPelvisSpeedMps = std::max(r.maxPelvisSpeedMps, double((pm.joints[f].row(0) - pm.joints[f - 1].row(0)).norm()) * res.motion.fps);
    // toe skating over the walking steps' frames (each step's frames as one piece)
    BodyWorkspace ws = makeWorkspace(body);
    const FootRest rest = footRest(body, res.motion.beta, ws);
    double skate = 0, weight = 0;
    for (const SynthesisResult::Step& st : res.steps) {
      if (st.kind != EndAction::Walk || st.last - st.first < 4) continue;
      const std::vector<Points> piece(pm.joints.begin() + st.first, pm.joints.begin() + st.last + 1);
      const GaitMetrics g = gaitMetrics(piece, res.motion.fps, scene.ps.sdf.floorY(), rest);
      skate += g.footSkateToeMps * piece.size(), weight += double(piece.size());
    }
    r.walkToeSkateMps = weight > 0 ? skate / weight : 0;
    r.motion = res.motion;
  } catch (const Error& e) {
    r.error = e.what();
  }
  r.elapsedS = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace lm
