// The evaluation's scenes, long-term cases and methods (eval_cases.h, docs/eval.md).
#include "longmotion/eval_cases.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <map>
#include <random>

#include "longmotion/planner.h"
#include "longmotion/room_generator.h"
#include "longmotion/scene.h"

namespace lm {

namespace {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }


// Number of segments the synthesizer will use for a walk between a and b (0 when unplannable).
int walkSegments(const WalkableMap& m, const Eigen::Vector2f& a, const Eigen::Vector2f& b, float* length = nullptr) {
  try {
    const PlannedPath p = planPath(m, a, b);
    if (length) *length = p.length;
    return int(placeSubgoals(p).size());
  } catch (const Error&) {
    return 0;
  }
}

}  // namespace

std::vector<EvalScene> loadEvalScenes(const std::string& scenesDir, int rooms, int roomSeed,
                                      const std::function<void(const std::string&, double)>& onPrepared) {
  if (scenesDir == "none" && rooms == 0) throw Error("eval: no scenes (give --scenes DIR or --rooms N > 0)");
  if (scenesDir != "none" && !fs::is_directory(scenesDir)) throw Error("eval: --scenes " + scenesDir + ": not a directory");
  std::vector<EvalScene> scenes;
  if (scenesDir != "none") {
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(scenesDir))
      if (e.is_regular_file() && (e.path().extension() == ".glb" || e.path().extension() == ".GLB")) files.push_back(e.path());
    std::sort(files.begin(), files.end());
    if (files.empty()) throw Error("eval: --scenes " + scenesDir + ": no .glb rooms in it");
    for (const fs::path& f : files) {
      const auto t0 = Clock::now();
      EvalScene s;
      s.name = f.stem().string();
      s.group = "rooms";
      s.ps = prepareScene(loadScene(f.string()));
      if (onPrepared) onPrepared(s.name, since(t0));
      scenes.push_back(std::move(s));
    }
  }
  for (int r = 0; r < rooms; ++r) {
    const auto t0 = Clock::now();
    RoomOptions ro;
    ro.seed = std::uint64_t(roomSeed + r);
    EvalScene s;
    s.name = "room " + std::to_string(roomSeed + r);
    s.group = "generated";
    s.ps = prepareScene(generateRoom(ro).scene);
    if (onPrepared) onPrepared(s.name, since(t0));
    scenes.push_back(std::move(s));
  }
  return scenes;
}

bool randomWalkablePoint(const WalkableMap& m, std::mt19937_64& rng, Eigen::Vector2f& p) {
  for (int tries = 0; tries < 2000; ++tries) {
    const int i = int(rng() % std::uint64_t(m.nx())), k = int(rng() % std::uint64_t(m.nz()));
    if (m.walkable(i, k) && m.component(i, k) == 0) {
      p = Eigen::Vector2f(m.x0() + (i + 0.5f) * m.cell(), m.z0() + (k + 0.5f) * m.cell());
      return true;
    }
  }
  return false;
}

const char* evalCaseKind(const EvalCase& c) { return c.action == EndAction::Sit ? "sit" : "walk"; }

std::vector<EvalCase> makeEvalCases(const std::vector<EvalScene>& scenes, int walkPerLength, std::uint64_t baseSeed) {
  std::vector<EvalCase> cases;
  // path length ranges giving exactly S pieces of 1.0–1.6 m (planner.h)
  const float lo[4] = {0, 1.1f, 2.2f, 3.3f}, hi[4] = {0, 1.6f, 3.2f, 4.8f};
  for (size_t si = 0; si < scenes.size(); ++si) {
    const WalkableMap& m = scenes[si].ps.walk;
    for (int S = 1; S <= 3; ++S) {
      std::mt19937_64 rng(baseSeed * 1000003ull + si * 101ull + std::uint64_t(S));
      int got = 0;
      for (int tries = 0; tries < 600 && got < walkPerLength; ++tries) {
        Eigen::Vector2f a, b;
        if (!randomWalkablePoint(m, rng, a) || !randomWalkablePoint(m, rng, b)) break;
        const float d = (b - a).norm();
        if (d < lo[S] * 0.6f || d > hi[S]) continue;
        float len = 0;
        if (walkSegments(m, a, b, &len) != S || len < lo[S] || len > hi[S]) continue;
        EvalCase c;
        c.scene = int(si), c.segments = S, c.start = a, c.end = b;
        c.seed = baseSeed + cases.size();
        c.label = scenes[si].name + " walk " + std::to_string(2 * S) + " s #" + std::to_string(got + 1);
        cases.push_back(c);
        ++got;
      }
    }
    // sit: walk to the approach point of a seat (S − 1 segments) + the sit-down segment
    const Scene& sc = scenes[si].ps.scene;
    std::vector<std::pair<const Affordance*, SitTarget>> seats;
    for (const SceneObject& o : sc.objects)
      for (const Affordance& a : o.affordances) {
        if (a.kind != Affordance::Kind::Seat) continue;
        try {
          const SitTarget t = sitTarget(a, m);
          // synthesize picks the nearest seat to `end`: use the seat centre
          if (nearestSeat(sc, Eigen::Vector2f(a.center.x(), a.center.z())) == &a) seats.push_back({&a, t});
        } catch (const Error&) {
        }
      }
    for (int S = 2; S <= 3 && !seats.empty(); ++S) {
      std::mt19937_64 rng(baseSeed * 7777ull + si * 131ull + std::uint64_t(S));
      const auto& [seat, t] = seats[size_t(S - 2) % seats.size()];
      for (int tries = 0; tries < 600; ++tries) {
        Eigen::Vector2f a;
        if (!randomWalkablePoint(m, rng, a)) break;
        float len = 0;
        if (walkSegments(m, a, t.approach, &len) != S - 1 || len < lo[S - 1]) continue;
        EvalCase c;
        c.scene = int(si), c.segments = S, c.action = EndAction::Sit, c.start = a;
        c.end = Eigen::Vector2f(seat->center.x(), seat->center.z());
        c.seed = baseSeed + cases.size();
        c.label = scenes[si].name + " sit " + std::to_string(2 * S) + " s";
        cases.push_back(c);
        break;
      }
    }
  }
  return cases;
}

std::vector<EvalCase> selectEvalCases(const std::vector<EvalCase>& all, const std::vector<int>& segments, int limit) {
  std::vector<EvalCase> cases;
  std::map<std::string, int> seen;
  for (const EvalCase& c : all) {
    if (std::find(segments.begin(), segments.end(), c.segments) == segments.end()) continue;
    if (limit == 0 || seen[std::string(evalCaseKind(c)) + std::to_string(c.segments)]++ < limit) cases.push_back(c);
  }
  return cases;
}

const std::vector<std::string>& evalMethodKeys() {
  static const std::vector<std::string> k = {"linear", "route_cvae", "hsnms", "basenet", "ours_noscene", "ours_tonly", "paper", "ours", "ours_mm"};
  return k;
}

std::vector<std::string> parseEvalMethodKeys(const std::string& list) {
  std::vector<std::string> keys;
  const std::string m = list + ",";
  for (size_t p = 0, q; (q = m.find(',', p)) != std::string::npos; p = q + 1)
    if (q > p) keys.push_back(m.substr(p, q - p));
  const auto& known = evalMethodKeys();
  for (auto& k : keys)
    if (std::find(known.begin(), known.end(), k) == known.end())
      throw Error("--methods: unknown method '" + k + "' (linear, route_cvae, hsnms, basenet, ours_noscene, ours_tonly, paper, ours)");
  if (keys.empty()) throw Error("--methods: empty list");
  return keys;
}

EvalModels EvalModels::load(const std::string& dir) {
  if (!fs::is_directory(dir)) throw Error("eval: --models " + dir + ": not a directory");
  for (const char* f : {"pose_prior", "route_ours", "pose_ours", "cvae_ours", "motion_db"})
    if (!fs::exists(dir + "/" + f + ".safetensors"))
      throw Error("eval: " + dir + "/" + f + ".safetensors is missing (the evaluation needs the ours weights)");
  EvalModels m;
  m.dir = dir;
  m.sm = SynthesisModels::load(dir, NetVariant::Ours);
  m.routePaper = loadNetIfExists<RouteNet>(dir + "/route_paper.safetensors", "route");
  m.posePaper = loadNetIfExists<PoseNet>(dir + "/pose_paper.safetensors", "pose");
  m.baseOurs = loadNetIfExists<BaseNet>(dir + "/base_ours.safetensors", "base");
  m.basePaper = loadNetIfExists<BaseNet>(dir + "/base_paper.safetensors", "base");
  m.routeNoSceneFile = loadNetIfExists<RouteNet>(dir + "/route_ours_noscene.safetensors", "route");
  m.poseNoSceneFile = loadNetIfExists<PoseNet>(dir + "/pose_ours_noscene.safetensors", "pose");
  m.routeNoScene = m.routeNoSceneFile.get();
  m.poseNoScene = m.poseNoSceneFile.get();
  for (size_t k = 0; (!m.routeNoScene || !m.poseNoScene) && k < m.sm.routes.size(); ++k)
    if (!m.sm.routes[k]->config().useScene)  // the committed ours holds its no-scene members (models/README.md)
      m.routeNoScene = m.sm.routes[k].get(), m.poseNoScene = m.sm.poses[k].get();
  m.routeTOnly = loadNetIfExists<RouteNet>(dir + "/route_ours_tonly.safetensors", "route");
  if (!m.routePaper || !m.posePaper) m.missing.push_back("route_paper/pose_paper");
  if (!m.baseOurs) m.missing.push_back("base_ours");
  if (!m.basePaper) m.missing.push_back("base_paper");
  if (!m.routeNoScene || !m.poseNoScene) m.missing.push_back("route_ours_noscene/pose_ours_noscene");
  if (!m.routeTOnly) m.missing.push_back("route_ours_tonly");
  return m;
}

std::vector<EvalMethod> evalMethods(const EvalModels& models, const MotionBank& bank, const std::vector<std::string>& keys) {
  const SynthesisModels& sm = models.sm;
  std::vector<EvalMethod> lms;
  lms.push_back({"linear interpolation", "linear", false, segmentsLinear()});
  lms.push_back({"Route+CVAE", "route_cvae", true, segmentsRouteCvae(*sm.routes[0], *sm.cvae, 99)});
  lms.push_back({"HSNMS-like retrieval", "hsnms", false, segmentsRetrieval(bank)});
  if (models.baseOurs) lms.push_back({"BaseNet", "basenet", true, segmentsBase(*models.baseOurs, "BaseNet")});
  if (models.routeNoScene && models.poseNoScene)
    lms.push_back({"Ours, no scene", "ours_noscene", false, segmentsRoutePose(*models.routeNoScene, *models.poseNoScene, "Ours, no scene")});
  if (models.routeTOnly)
    lms.push_back({"Ours, RouteNet(t) only", "ours_tonly", true, segmentsRoutePose(*models.routeTOnly, *sm.poses[0], "t only")});
  if (models.routePaper && models.posePaper)
    lms.push_back({"paper variant nets", "paper", true, segmentsRoutePose(*models.routePaper, *models.posePaper, "paper variant")});
  lms.push_back({"Ours", "ours", true, segmentsRoutePose(sm.routeMembers(), sm.poseMembers(), "Ours")});
  if (sm.motion)
    lms.push_back({"Ours + motion matching", "ours_mm", true, segmentsRoutePose(sm.routeMembers(), sm.poseMembers(), "Ours"),
                   Locomotion::Matching});
  if (!keys.empty())
    lms.erase(std::remove_if(lms.begin(), lms.end(),
                             [&](const EvalMethod& m) { return std::find(keys.begin(), keys.end(), m.key) == keys.end(); }),
              lms.end());
  if (lms.empty()) throw Error("--methods: none of the listed methods has its weights in " + models.dir);
  return lms;
}

}  // namespace lm
