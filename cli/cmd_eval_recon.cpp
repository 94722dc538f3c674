// `longmotion eval recon`: reconstruction of held-out segments given their ground-truth start
// and end bodies (docs/eval.md) for every trained variant in a models folder and the linear
// interpolation baseline, per class group; and the sub-goal CVAE at held-out sub-goals
// (penetration, diversity, sitting at seated sub-goals). Markdown + JSON.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "cli.h"
#include "longmotion/mannequin.h"
#include "longmotion/nn/safetensors.h"
#include "longmotion/subgoal_fit.h"
#include "longmotion/training.h"

namespace lm::cli {

namespace {
namespace fs = std::filesystem;


const char* groupOf(SegmentClass c) {
  switch (c) {
    case SegmentClass::Walk:
    case SegmentClass::Turn: return "locomotion";
    case SegmentClass::SitDown:
    case SegmentClass::StandUp:
    case SegmentClass::LieDown:
    case SegmentClass::GetUp: return "sit_lie";
    default: return "other";
  }
}

nlohmann::json reconJson(const ReconMetrics& m) {
  return {{"segments", m.segments}, {"l1_t_x100", m.l1t}, {"l1_r_x100", m.l1r}, {"l1_p_x100", m.l1p},
          {"mpjpe_mm", m.mpjpeMm}, {"mpvpe_mm", m.mpvpeMm}, {"v2v_mm", m.v2vMm},
          {"inside_pct", m.insidePct}, {"deepest_mm", m.deepestMm}};
}
}  // namespace

int evalRecon(const std::vector<std::string>& argv) {
  if (!argv.empty() && (argv[0] == "--help" || argv[0] == "-h")) {
    std::printf(
        "usage: longmotion eval recon [--data FILE] [--models DIR] [--split test|validation] [--out DIR]\n"
        "                             [--limit N] [--samples K] [--json]\n"
        "  Reconstruction of held-out segments from their ground-truth start and end bodies for every\n"
        "  network in DIR (default models) and linear interpolation: L1 x100 of t, r (6D), p; MPJPE,\n"
        "  MPVPE, neighbour v2v (mm), per class group; the sub-goal CVAE at held-out sub-goals: vertices\n"
        "  inside the scene (%%), APD over K samples (m), sitting rate at seated sub-goals, raw and after\n"
        "  SubgoalFit (the synthesizer's placement). Writes\n"
        "  OUT/recon_<split>.md and .json (default OUT = DIR/logs).\n");
    return 0;
  }
  Args a(argv, {"json"}, {"data", "models", "split", "out", "limit", "samples"}, "eval recon");
  const std::string data = a.get("data", "out/dataset.safetensors");
  const std::string models = modelsDir(a);
  const std::string splitS = a.get("split", "test");
  if (splitS != "test" && splitS != "validation") throw Error("--split: expected test or validation, got '" + splitS + "'");
  const Split split = splitS == "test" ? Split::Test : Split::Validation;
  const std::string out = a.get("out", models + "/logs");
  const int limit = a.integer("limit", 0, 0, 1 << 30);
  const int K = a.integer("samples", 10, 2, 100);
  const TrainingData d = loadTrainingData(data);
  const BodyModel body = buildMannequin();
  PosePrior prior(1);
  prior.load(models + "/pose_prior.safetensors");

  std::vector<int> segs = d.segmentIndices(split);
  if (limit > 0 && int(segs.size()) > limit) segs.resize(size_t(limit));
  struct Method {
    std::string name;
    std::vector<std::shared_ptr<RouteNet>> route;  // ensemble members (usually one); shared with the "member 1 alone" row
    std::vector<std::shared_ptr<PoseNet>> pose;
    std::unique_ptr<BaseNet> base;
    bool interp = false;
    size_t firstOnly = 0;    // > 0: only the first member of route / pose (an ensemble's member alone)
    bool truth = false;      // the motion capture itself: the scene columns' reference
    bool swapScene = false;  // the same networks fed another segment's scene: does the prediction use it?
  };
  std::vector<Method> methods;
  {
    Method gt{"ground truth (motion capture)", {}, {}, nullptr, false};
    gt.truth = true;
    methods.push_back(std::move(gt));
  }
  methods.push_back(Method{"linear interpolation", {}, {}, nullptr, true});
  using Routes = std::vector<std::shared_ptr<RouteNet>>;
  using Poses = std::vector<std::shared_ptr<PoseNet>>;
  // an ensemble's row, its first pair alone (ablations are single networks: like with like) and,
  // when it reads the scene, the same networks given other segments' scenes
  auto addEnsemble = [&](const std::string& label, const std::string& members, const Routes& rs, const Poses& ps) {
    if (rs.size() < 2) {  // a single network: its plain name, as before ensembles
      methods.push_back(Method{label, rs, ps, nullptr, false});
      return;
    }
    methods.push_back(Method{label + " (" + members + ")", rs, ps, nullptr, false});
    methods.push_back(Method{label + ", member 1 alone", {rs[0]}, {ps[0]}, nullptr, false});
    bool scene = false;
    for (auto& r : rs) scene = scene || r->config().useScene;
    if (!scene) return;
    Method swapped{label + " (" + members + "), scene of other segments", rs, ps, nullptr, false};
    swapped.swapScene = true;
    methods.push_back(std::move(swapped));
  };
  bool oursHoldsNoScene = false;  // the committed ours ensemble: members with and without scene input
  auto addPair = [&](const std::string& label, const std::string& r, const std::string& p) {
    auto rl = loadNetMembersIfExists<RouteNet>(models + "/" + r + ".safetensors", "route");
    auto ql = loadNetMembersIfExists<PoseNet>(models + "/" + p + ".safetensors", "pose");
    Routes rs{std::make_move_iterator(rl.begin()), std::make_move_iterator(rl.end())};
    Poses ps{std::make_move_iterator(ql.begin()), std::make_move_iterator(ql.end())};
    if (rs.empty() || ps.empty()) return;
    if (rs.size() != ps.size() && rs.size() > 1 && ps.size() > 1)
      throw Error(models + ": " + r + " has " + std::to_string(rs.size()) + " members, " + p + " " + std::to_string(ps.size()));
    if (rs.size() != ps.size()) {
      // a single-network ablation against an ensemble (t only + ours' PoseNet): its first member
      Method m{label, {rs[0]}, {ps[0]}, nullptr, false, 1};
      methods.push_back(std::move(m));
      return;
    }
    {
      std::vector<const RouteNet*> rv;
      std::vector<const PoseNet*> pv;
      for (size_t k = 0; k < rs.size(); ++k) rv.push_back(rs[k].get()), pv.push_back(ps[k].get());
      checkSegmentPairs(rv, pv, models + "/" + r + " + " + p);
    }
    Routes rScene, rFree;
    Poses pScene, pFree;
    for (size_t k = 0; k < rs.size(); ++k) {
      (rs[k]->config().useScene ? rScene : rFree).push_back(rs[k]);
      (rs[k]->config().useScene ? pScene : pFree).push_back(ps[k]);
    }
    const std::string K = std::to_string(rs.size()) + " members";
    if (rScene.empty() || rFree.empty()) {
      addEnsemble(label, K, rs, ps);
      return;
    }
    // mixed: the whole ensemble, then each half alone (the no-scene half is the no-scene ablation)
    addEnsemble(label, K + ": " + std::to_string(rScene.size()) + " with scene input, " + std::to_string(rFree.size()) + " without", rs, ps);
    methods.push_back(Method{label + ", its " + std::to_string(rScene.size()) + " members with scene input", rScene, pScene, nullptr, false});
    addEnsemble("ours, no scene", std::to_string(rFree.size()) + " members", rFree, pFree);
    oursHoldsNoScene = true;
  };
  addPair("paper RouteNet + PoseNet", "route_paper", "pose_paper");
  addPair("ours RouteNet + PoseNet", "route_ours", "pose_ours");
  if (!oursHoldsNoScene) addPair("ours, no scene", "route_ours_noscene", "pose_ours_noscene");
  addPair("ours, RouteNet t only", "route_ours_tonly", "pose_ours");
  for (const std::string v : {"paper", "ours"}) {
    Method m{v + " BaseNet", {}, {}, loadNetIfExists<BaseNet>(models + "/base_" + v + ".safetensors", "base"), false};
    if (m.base) methods.push_back(std::move(m));
  }

  nlohmann::json J;
  J["split"] = splitS;
  J["dataset"] = data;
  std::string md = "# Reconstruction on the " + splitS + " subjects\n\nGround-truth start and end bodies; 60 in-between frames per segment; "
                   "dataset `" + fs::path(data).filename().string() + "`. L1 ×100 of t (m), r (6D), p (latent); MPJPE over the 22 body joints, "
                   "MPVPE over every 4th vertex, neighbour v2v = error of per-frame vertex displacement (mm). "
                   "In the paired scene (the recipe's furniture as exact box SDFs and the floor, every 4th vertex of the in-between frames): "
                   "inside = vertices with SDF < 0 (%), deepest = the deepest vertex per frame (mm), each the mean over frames; the ground truth row is the "
                   "motion capture's own contact with the furniture and floor it was paired with.\n\n";
  const char* groups[] = {"all", "locomotion", "sit_lie", "other"};
  for (const char* g : groups) {
    std::vector<int> idx;
    for (int i : segs)
      if (std::string(g) == "all" || groupOf(d.segments[size_t(i)].cls) == std::string(g)) idx.push_back(i);
    if (idx.empty()) continue;
    md += "## " + std::string(g) + " (" + std::to_string(idx.size()) + " segments)\n\n| method | L1 t | L1 r | L1 p | MPJPE | MPVPE | v2v | inside % | deepest mm |\n|---|---|---|---|---|---|---|---|---|\n";
    for (Method& m : methods) {
      ReconMetrics rm;
      for (size_t i = 0; i < idx.size(); i += 32) {
        std::vector<int> part(idx.begin() + i, idx.begin() + std::min(idx.size(), i + 32));
        const NetConfig* cfg = !m.route.empty() ? &m.route[0]->config() : m.base ? &m.base->config() : nullptr;
        BatchOptions bo;
        bo.points = cfg ? cfg->points : 512;
        bo.world = cfg && cfg->variant == NetVariant::Paper;
        SegmentBatch b;
        makeSegmentBatch(d, part, body, bo, nullptr, b);
        if (m.swapScene) {
          // each segment gets the scene of the segment half the group away (other clips, other
          // scenes): its crop, and probes of its boxes along this segment's path; targets and the
          // boxes the metrics use stay its own
          std::vector<int> donors;
          for (size_t j = 0; j < part.size(); ++j) donors.push_back(idx[(i + j + idx.size() / 2) % idx.size()]);
          SegmentBatch db;
          makeSegmentBatch(d, donors, body, bo, nullptr, db);
          b.points = db.points;
          BodyWorkspace ws = makeWorkspace(body);
          for (int j = 0; j < b.size(); ++j) {
            const auto& bx = db.boxes[size_t(j)];
            sceneProbeFeatures(b.interp.ptr() + size_t(j) * kSegT * kBodyVec,
                               restPelvis(body, d.segments[size_t(part[size_t(j)])].beta, ws),
                               [&](const Vec3& p) { return recipeSceneSdf(bx, p); },
                               b.probes.ptr() + size_t(j) * kSegT * kSceneProbes);
          }
        }
        nn::Tensor pred;
        if (m.truth) pred = b.target;
        else if (m.interp) pred = b.interp;
        else if (m.base) pred = predictSegmentsBase(*m.base, b);
        else if (m.firstOnly) pred = predictSegments(*m.route[0], *m.pose[0], b);
        else {
          std::vector<const RouteNet*> rs;
          std::vector<const PoseNet*> ps;
          for (auto& r : m.route) rs.push_back(r.get());
          for (auto& q : m.pose) ps.push_back(q.get());
          pred = predictSegments(rs, ps, b);
        }
        accumulateRecon(body, prior, b, pred, rm);
      }
      finishRecon(rm);
      J["recon"][g][m.name] = reconJson(rm);
      char line[320];
      if (m.truth)
        std::snprintf(line, sizeof line, "| %s | | | | | | | %.2f | %.1f |\n", m.name.c_str(), rm.insidePct, rm.deepestMm);
      else
        std::snprintf(line, sizeof line, "| %s | %.2f | %.2f | %.2f | %.1f | %.1f | %.2f | %.2f | %.1f |\n", m.name.c_str(), rm.l1t,
                      rm.l1r, rm.l1p, rm.mpjpeMm, rm.mpvpeMm, rm.v2vMm, rm.insidePct, rm.deepestMm);
      md += line;
      std::fprintf(stderr, "eval recon: %-10s %-40s MPJPE %6.1f mm  inside %.2f %%  deepest %.1f mm\n", g, m.name.c_str(), rm.mpjpeMm,
                   rm.insidePct, rm.deepestMm);
    }
    md += "\n";
  }

  // ---- sub-goal CVAE: raw samples, and as the synthesizer uses them (SubgoalFit: snapped to the
  // condition's floor point and heading, placed on the support, fitted to the scene)
  std::vector<int> sgs = d.subgoalIndices(split);
  if (limit > 0 && int(sgs.size()) > limit) sgs.resize(size_t(limit));
  md += "## SubgoalCVAE at held-out sub-goals (" + std::to_string(sgs.size()) + ", " + std::to_string(K) + " samples each)\n\n"
        "Penetration: vertices with SDF < 0 in the paired scene (%, mean over samples). APD: mean pairwise joint distance over the K "
        "samples (m). Sit: seated sub-goals whose sample has a gluteus vertex within 5 cm of a seat surface; strict: and both soles "
        "within 5 cm of a surface and at most 2 % of the vertices deeper than 2 cm. `+ fit`: the samples after SubgoalFit "
        "(subgoal_fit.h), as the synthesizer places them.\n\n"
        "| model | penetration % | APD m | seated sub-goals | sit rate | strict sit rate |\n|---|---|---|---|---|---|\n";
  for (const std::string v : {"paper", "ours"}) {
    auto net = loadNetIfExists<SubgoalCVAE>(models + "/cvae_" + v + ".safetensors", "cvae");
    if (!net) continue;
    BatchOptions bo;
    bo.points = net->config().points;
    bo.world = net->config().variant == NetVariant::Paper;
    BodyWorkspace ws = makeWorkspace(body);
    const auto& glute = body.contactParts.at("gluteus");
    const std::vector<int>* soles[2] = {&body.contactParts.at("left_foot_sole"), &body.contactParts.at("right_foot_sole")};
    struct Acc {
      double pen = 0, apd = 0;
      long penN = 0, apdN = 0, seated = 0, sat = 0, strict = 0;
      std::vector<float> seatDist, gluteAboveSeat;  // seated samples: gluteus–seat distance, lowest gluteus above the seat top
    };
    Acc acc[2];  // raw, fitted
    double fitSeconds = 0;
    nn::Rng rng(12345);
    for (size_t i = 0; i < sgs.size(); i += 16) {
      std::vector<int> part(sgs.begin() + i, sgs.begin() + std::min(sgs.size(), i + 16));
      SubgoalBatch b;
      makeSubgoalBatch(d, part, body, bo, nullptr, b);
      std::vector<SubgoalTarget> targets;
      if (!bo.world)  // the `ours` condition holds the floor point and heading in the crop frame
        for (int s = 0; s < b.size(); ++s) {
          const float* cd = b.cond.ptr() + size_t(s) * kCvaeCondDim;
          targets.push_back({cd[0], cd[1], std::atan2(cd[2], cd[3])});
        }
      std::vector<std::vector<Points>> joints[2];
      std::vector<int> sitHits[2], strictHits[2];
      for (int f = 0; f < 2; ++f) joints[f].resize(part.size()), sitHits[f].assign(part.size(), 0), strictHits[f].assign(part.size(), 0);
      for (int k = 0; k < K; ++k) {
        const nn::Tensor raw = sampleSubgoals(*net, b, &rng);
        const auto t0 = std::chrono::steady_clock::now();
        const nn::Tensor fitted =
            fitSubgoalBodies(body, prior, raw, b.beta, b.state, targets, [&](nn::Tape& t, nn::Var p) { return boxSdfOp(t, p, b.boxes); })
                .bodies;
        fitSeconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        for (int f = 0; f < 2; ++f) {
          const nn::Tensor& y = f == 0 ? raw : fitted;
          Acc& A = acc[f];
          for (int s = 0; s < b.size(); ++s) {
            const float* v = y.ptr() + size_t(s) * kBodyVec;
            const auto& boxes = b.boxes[size_t(s)];
            bodyForward(body, bodyParamsOf(v, prior, Eigen::Map<const Eigen::Matrix<float, kBetas, 1>>(b.beta.ptr() + size_t(s) * kBetas)),
                        ws, ForwardOptions{true});
            int inside = 0, deep = 0;
            for (int q = 0; q < body.numVertices(); ++q) {
              const float sd = boxUnionSdf(boxes, ws.vertices.row(q).transpose());
              inside += sd < 0, deep += sd < -0.02f;
            }
            A.pen += double(inside) / body.numVertices(), ++A.penN;
            joints[f][size_t(s)].push_back(ws.joints.topRows(22));
            if (b.state[size_t(s)] == BodyState::Seated) {
              std::vector<OrientedBox> seats;
              for (const auto& ob : boxes)
                if (ob.seat) seats.push_back(ob);
              float best = 1e9f, low = 1e9f, feet = 0;
              for (int q : glute) {
                best = std::min(best, std::abs(boxUnionSdf(seats, ws.vertices.row(q).transpose())));
                low = std::min(low, ws.vertices(q, 1));
              }
              for (const auto* sole : soles) {
                float m = 1e9f;
                for (int q : *sole) m = std::min(m, std::abs(boxUnionSdf(boxes, ws.vertices.row(q).transpose())));
                feet = std::max(feet, m);
              }
              const bool sits = best <= 0.05f;
              sitHits[f][size_t(s)] += sits;
              strictHits[f][size_t(s)] += sits && feet <= 0.05f && deep <= 0.02 * body.numVertices();
              A.seatDist.push_back(best);
              // the seat under the sub-goal: nearest the condition's pelvis floor point (cond x, z)
              const float* cd = b.cond.ptr() + size_t(s) * kCvaeCondDim;
              const float top = nearestSeatTop(boxes, cd[0], cd[1]);
              if (std::isfinite(top)) A.gluteAboveSeat.push_back(low - top);
            }
          }
        }
      }
      for (int f = 0; f < 2; ++f)
        for (int s = 0; s < b.size(); ++s) {
          double sum = 0;
          int n = 0;
          const auto& J = joints[f][size_t(s)];
          for (int x = 0; x < K; ++x)
            for (int y2 = x + 1; y2 < K; ++y2, ++n) sum += (J[size_t(x)] - J[size_t(y2)]).rowwise().norm().mean();
          acc[f].apd += sum / std::max(1, n), ++acc[f].apdN;
          if (b.state[size_t(s)] == BodyState::Seated)
            acc[f].seated += K, acc[f].sat += sitHits[f][size_t(s)], acc[f].strict += strictHits[f][size_t(s)];
        }
    }
    auto median = [](std::vector<float> x) {
      if (x.empty()) return std::nan("");
      std::nth_element(x.begin(), x.begin() + x.size() / 2, x.end());
      return double(x[x.size() / 2]);
    };
    for (int f = 0; f < 2; ++f) {
      const Acc& A = acc[f];
      const std::string name = f == 0 ? v : v + " + fit";
      const double penPct = A.penN ? 100 * A.pen / A.penN : 0, apdM = A.apdN ? A.apd / A.apdN : 0;
      const double sitRate = A.seated ? double(A.sat) / A.seated : std::nan("");
      const double strictRate = A.seated ? double(A.strict) / A.seated : std::nan("");
      nlohmann::json& j = J["cvae"][f == 0 ? v : v + "_fit"];
      j = {{"subgoals", sgs.size()}, {"samples", K}, {"penetration_pct", penPct}, {"apd_m", apdM},
           {"seated_subgoals", A.seated / K}, {"sit_rate", sitRate}, {"strict_sit_rate", strictRate},
           {"seated_gluteus_seat_distance_median_m", median(A.seatDist)},
           {"seated_gluteus_above_seat_top_median_m", median(A.gluteAboveSeat)}};
      if (f == 1) j["fit_seconds_per_body"] = fitSeconds / std::max<double>(1, double(A.penN));
      char line[256];
      std::snprintf(line, sizeof line, "| %s | %.2f | %.3f | %ld | %.2f | %.2f |\n", name.c_str(), penPct, apdM, A.seated / K, sitRate,
                    strictRate);
      md += line;
      std::fprintf(stderr,
                   "eval recon: cvae %-10s penetration %.2f %%  APD %.3f m  sit %.2f strict %.2f (%ld seated; gluteus-seat median %.3f m, "
                   "lowest gluteus %.3f m above the seat top)\n",
                   name.c_str(), penPct, apdM, sitRate, strictRate, A.seated / K, median(A.seatDist), median(A.gluteAboveSeat));
    }
  }
  fs::create_directories(out);
  writeFileAtomic(out + "/recon_" + splitS + ".md", md);
  writeFileAtomic(out + "/recon_" + splitS + ".json", J.dump(2));
  if (a.has("json")) std::printf("%s\n", J.dump().c_str());
  else std::printf("%s", md.c_str());
  return 0;
}

}  // namespace lm::cli
