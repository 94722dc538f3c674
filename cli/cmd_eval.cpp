// `longmotion eval` (no subject, or `eval all`): the paper's tables on our data
// (docs/eval.md). Reconstruction of held-out test segments from their ground-truth start and end
// bodies (Table 1, Table 4's ground-truth column), long-term runs of 2, 4 and 6 seconds in held-out
// rooms for every baseline with and without the optimization (Table 2 in-scene scores, Table 3 with
// automatic scores in place of the human study, Table 4 neighbour v2v), diversity (APD over 10
// seeds). Markdown, CSV, a self-contained HTML report, JSON.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "cli.h"
#include "longmotion/eval_cases.h"
#include "longmotion/mannequin.h"
#include "longmotion/metrics.h"
#include "longmotion/nn/safetensors.h"
#include "longmotion/training.h"

namespace lm::cli {

namespace {
namespace fs = std::filesystem;
using json = nlohmann::json;
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }


std::string pm(double m, double s, int prec) { return std::isfinite(m) ? formatFixed(m, prec) + " ± " + formatFixed(s, prec) : "–"; }

// ------------------------------------------------------------------ tables

struct Table {
  std::string id, title, note;
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::string markdown() const {
    std::string s = "## " + title + "\n\n" + (note.empty() ? "" : note + "\n\n") + "|";
    for (auto& h : header) s += " " + h + " |";
    s += "\n|";
    for (size_t i = 0; i < header.size(); ++i) s += i == 0 ? "---|" : "---:|";
    s += "\n";
    for (auto& r : rows) {
      s += "|";
      for (auto& c : r) s += " " + c + " |";
      s += "\n";
    }
    return s + "\n";
  }
  std::string csv() const {
    // "m ± s" cells become two columns "<header>" and "<header> sd"
    auto q = [](const std::string& v) { return v.find_first_of(",\"") != std::string::npos ? "\"" + v + "\"" : v; };
    std::vector<bool> split(header.size(), false);
    for (auto& r : rows)
      for (size_t i = 0; i < r.size() && i < header.size(); ++i)
        if (r[i].find(" ± ") != std::string::npos) split[i] = true;
    std::string s;
    for (size_t i = 0; i < header.size(); ++i) s += (i ? "," : "") + q(header[i]) + (split[i] ? "," + q(header[i] + " sd") : "");
    s += "\n";
    for (auto& r : rows) {
      for (size_t i = 0; i < r.size(); ++i) {
        std::string a = r[i], b = "";
        const size_t p = a.find(" ± ");
        if (p != std::string::npos) b = a.substr(p + std::string(" ± ").size()), a = a.substr(0, p);
        else if (i < split.size() && split[i]) b = a;  // "–" in both
        s += (i ? "," : "") + q(a) + (i < split.size() && split[i] ? "," + q(b) : "");
      }
      s += "\n";
    }
    return s;
  }
  std::string html() const {
    std::string s = "<h2>" + htmlEscape(title) + "</h2>\n" + (note.empty() ? "" : "<p>" + htmlEscape(note) + "</p>\n") + "<table><tr>";
    for (auto& h : header) s += "<th>" + htmlEscape(h) + "</th>";
    s += "</tr>\n";
    for (auto& r : rows) {
      s += "<tr>";
      for (size_t i = 0; i < r.size(); ++i) s += (i ? "<td class=n>" : "<td>") + htmlEscape(r[i]) + "</td>";
      s += "</tr>\n";
    }
    return s + "</table>\n";
  }
  json toJson() const { return {{"id", id}, {"title", title}, {"note", note}, {"header", header}, {"rows", rows}}; }
};

// A grouped bar chart: one group per method, one bar per series (w/o opt, w/ opt).
std::string svgBars(const std::string& title, const std::string& unit, const std::vector<std::string>& groups,
                    const std::vector<std::string>& series, const std::vector<std::vector<double>>& values) {
  const int W = 760, H = 300, L = 60, R = 10, T = 30, B = 110;
  double vmax = 0;
  for (auto& g : values)
    for (double v : g)
      if (std::isfinite(v)) vmax = std::max(vmax, v);
  if (vmax <= 0) vmax = 1;
  const char* colors[] = {"#9aa5b1", "#1f6feb", "#d29922", "#2da44e"};
  std::string s = "<svg xmlns='http://www.w3.org/2000/svg' width='" + std::to_string(W) + "' height='" + std::to_string(H) +
                  "' font-family='sans-serif' font-size='11'>";
  s += "<text x='" + std::to_string(W / 2) + "' y='16' text-anchor='middle' font-size='13'>" + htmlEscape(title) + " (" +
       htmlEscape(unit) + ")</text>";
  const double plotW = W - L - R, plotH = H - T - B;
  s += "<line x1='" + std::to_string(L) + "' y1='" + std::to_string(T) + "' x2='" + std::to_string(L) + "' y2='" +
       std::to_string(int(T + plotH)) + "' stroke='black'/>";
  for (int k = 0; k <= 4; ++k) {
    const double v = vmax * k / 4, y = T + plotH - plotH * k / 4;
    s += "<text x='" + std::to_string(L - 4) + "' y='" + formatFixed(y + 4, 1) + "' text-anchor='end'>" + formatFixed(v, vmax < 1 ? 3 : 2) + "</text>";
    s += "<line x1='" + std::to_string(L) + "' y1='" + formatFixed(y, 1) + "' x2='" + std::to_string(W - R) + "' y2='" + formatFixed(y, 1) +
         "' stroke='#ddd'/>";
  }
  const double gw = plotW / std::max<size_t>(1, groups.size());
  const double bw = gw * 0.8 / std::max<size_t>(1, series.size());
  for (size_t g = 0; g < groups.size(); ++g) {
    for (size_t k = 0; k < series.size() && k < values[g].size(); ++k) {
      const double v = values[g][k];
      if (!std::isfinite(v)) continue;
      const double h = plotH * v / vmax, x = L + g * gw + gw * 0.1 + k * bw;
      s += "<rect x='" + formatFixed(x, 1) + "' y='" + formatFixed(T + plotH - h, 1) + "' width='" + formatFixed(bw - 1, 1) + "' height='" + formatFixed(h, 1) +
           "' fill='" + colors[k % 4] + "'><title>" + htmlEscape(groups[g] + ", " + series[k] + ": " + formatFixed(v, 4)) + "</title></rect>";
    }
    const double cx = L + g * gw + gw / 2, cy = T + plotH + 8;
    s += "<text transform='translate(" + formatFixed(cx, 1) + "," + formatFixed(cy, 1) + ") rotate(35)' text-anchor='start'>" + htmlEscape(groups[g]) +
         "</text>";
  }
  for (size_t k = 0; k < series.size(); ++k)
    s += "<rect x='" + std::to_string(W - 150) + "' y='" + std::to_string(24 + 14 * int(k)) + "' width='10' height='10' fill='" +
         colors[k % 4] + "'/><text x='" + std::to_string(W - 136) + "' y='" + std::to_string(33 + 14 * int(k)) + "'>" +
         htmlEscape(series[k]) + "</text>";
  return s + "</svg>";
}

// ------------------------------------------------------------------ statistics

struct Stat {
  double sum = 0, sq = 0;
  long n = 0;
  void add(double v) {
    if (!std::isfinite(v)) return;
    sum += v, sq += v * v, ++n;
  }
  double mean() const { return n ? sum / n : std::nan(""); }
  double sd() const { return n > 1 ? std::sqrt(std::max(0.0, (sq - sum * sum / n) / (n - 1))) : (n ? 0.0 : std::nan("")); }
};

// ------------------------------------------------------------------ scores of one run

struct RunScores {
  bool ok = false;
  std::string error;
  double nonCollision = 0, contact = 0, penMean = 0, penMax = 0, skate = 0, jerk = 0, goal = 0, v2v = 0, seconds = 0;
  int sit = -1;  // -1: not a sit request
  int frames = 0;
};

RunScores scoreRun(const BodyModel& body, const PreparedScene& ps, const SynthesisRequest& rq, const SynthesisResult& res) {
  RunScores s;
  const PosedMotion pm = poseMotion(body, res.motion, true);
  const SceneScores sc = sceneScores(ps.sdf, pm.vertices);
  s.nonCollision = sc.nonCollision, s.contact = sc.contact, s.penMean = sc.penetrationMean, s.penMax = sc.penetrationMax;
  const float floorY = ps.sdf.floorY();
  s.skate = footSkatingMps(pm.vertices, {body.contactParts.at("left_foot_sole"), body.contactParts.at("right_foot_sole")},
                           res.motion.fps, floorY);
  if (pm.joints.size() >= 4) {  // the 22 body joints, like MPJPE and APD (finger joints would dominate)
    PointSeq body22;
    for (const Points& j : pm.joints) body22.push_back(j.topRows(kMetricBodyJoints));
    s.jerk = meanJerk(body22, res.motion.fps);
  }
  const Eigen::Vector2f goal = res.sit ? res.sit->seated : rq.end;
  s.goal = goalErrorM(pm.joints.back().row(0).transpose(), goal);
  if (res.sit) s.sit = sitCheck(ps.sdf, pm.vertices.back(), body.contactParts.at("gluteus"), floorY).success ? 1 : 0;
  // neighbour v2v at every segment: its first / last in-between frame against its sub-goal bodies
  double v = 0;
  int n = 0;
  for (size_t k = 0; k + 1 < res.subgoalFrames.size(); ++k) {
    const int a = res.subgoalFrames[k], b = res.subgoalFrames[k + 1];
    if (b - a < 2) continue;
    const PointSeq seg = {pm.vertices[size_t(a)], pm.vertices[size_t(a + 1)], pm.vertices[size_t(b - 1)], pm.vertices[size_t(b)]};
    v += neighbourV2vX100(seg), ++n;
  }
  s.v2v = n ? v / n : std::nan("");
  s.frames = int(res.motion.frames.size());
  s.ok = true;
  return s;
}

}  // namespace

int evalAll(const std::vector<std::string>& argv) {
  if (!argv.empty() && (argv[0] == "--help" || argv[0] == "-h")) {
    std::printf(
        "usage: longmotion eval [all] [--data FILE] [--scenes DIR] [--out DIR] [--models DIR] [--limit N] [--json]\n"
        "                       [--rooms N] [--room-seed S] [--walk-cases N] [--apd-cases N] [--apd-seeds K]\n"
        "                       [--threads T] [--no-recon] [--no-opt] [--recon-limit N] [--methods K,..] [--lengths 2,4,6]\n"
        "  The paper's tables on our data (docs/eval.md): Table 1 reconstruction of the test split from\n"
        "  ground-truth start/end bodies; long-term runs of 2, 4 and 6 s (1-3 segments) in every GLB room\n"
        "  of DIR ('none': skip) and N generated rooms (seeds S, S+1, ..; default 2 rooms from 1001) for\n"
        "  every baseline (linear, Route+CVAE, HSNMS-like retrieval, BaseNet, ablations, ours) with and\n"
        "  without the optimization: Table 2 (non-collision, contact), Table 3 (automatic scores per\n"
        "  length), Table 4 (neighbour v2v), diversity (APD over K seeds, default 10). Writes OUT/eval.md,\n"
        "  OUT/table*.csv, OUT/runs.csv, OUT/report.html, OUT/eval.json (default OUT out/eval, FILE\n"
        "  out/dataset.safetensors, DIR none). --limit N: only the first N\n"
        "  cases of each kind (test segments, walk/sit runs per length, APD cases). Models: --models,\n"
        "  else $LONGMOTION_MODELS, else models (needs pose_prior, route_ours, pose_ours, cvae_ours, motion_db;\n"
        "  other weights are used when present). --methods: keys of the long-term methods to run (linear,\n"
        "  route_cvae, hsnms, basenet, ours_noscene, ours_tonly, paper, ours, ours_mm; default all available).\n"
        "  --lengths: seconds of the long-term runs (2, 4, 6).\n");
    return 0;
  }
  const auto T0 = Clock::now();
  Args a(argv, {"json", "no-recon", "no-opt"},
         {"data", "scenes", "out", "models", "limit", "rooms", "room-seed", "walk-cases", "apd-cases", "apd-seeds", "threads",
          "recon-limit", "methods", "lengths"},
         "eval");
  if (!a.positional().empty()) throw Error("eval: unexpected argument '" + a.positional()[0] + "' (subjects: all, recon)");
  const std::string data = a.get("data", "out/dataset.safetensors");
  const std::string models = modelsDir(a);
  const std::string scenesDir = a.get("scenes", "none");
  const std::string out = a.get("out", "out/eval");
  const int limit = a.integer("limit", 0, 0, 1 << 30);
  const int reconLimit = a.integer("recon-limit", limit ? limit : 0, 0, 1 << 30);
  const int rooms = a.integer("rooms", 2, 0, 100);
  const int roomSeed = a.integer("room-seed", 1001, 0, 1 << 30);
  int walkCases = a.integer("walk-cases", 3, 1, 1000);
  int apdCases = a.integer("apd-cases", 3, 0, 1000);
  const int apdSeeds = a.integer("apd-seeds", 10, 2, 100);
  const int threads = a.integer("threads", 2, 1, 64);
  const bool withOpt = !a.has("no-opt"), withRecon = !a.has("no-recon");
  std::vector<int> lengths;
  for (float v : a.has("lengths") ? a.floats("lengths", 3) : std::vector<float>{2, 4, 6}) {
    if (v != 2 && v != 4 && v != 6) throw Error("--lengths: expected seconds among 2, 4, 6, got " + formatFixed(v, 1));
    lengths.push_back(int(v) / 2);
  }
  const std::vector<std::string> methodKeys = a.has("methods") ? parseEvalMethodKeys(a.get("methods")) : std::vector<std::string>{};
  if (limit > 0) walkCases = std::min(walkCases, limit), apdCases = std::min(apdCases, limit);
  if (!fs::exists(data)) throw Error("eval: --data " + data + ": no such file (build it with `longmotion dataset build`)");
  if (scenesDir == "none" && rooms == 0) throw Error("eval: no scenes (give --scenes DIR or --rooms N > 0)");
  if (scenesDir != "none" && !fs::is_directory(scenesDir)) throw Error("eval: --scenes " + scenesDir + ": not a directory");
  auto log = [&](const char* f, auto... x) {
    std::fprintf(stderr, "eval [%6.1f s] ", since(T0));
    std::fprintf(stderr, f, x...);
    std::fprintf(stderr, "\n");
  };

  // ---------------------------------------------------------------- models, data
  const BodyModel body = buildMannequin();
  const EvalModels em = EvalModels::load(models);
  const SynthesisModels& sm = em.sm;
  const PosePrior& prior = *sm.prior;
  const RouteNet* routePaper = em.routePaper.get();
  const PoseNet* posePaper = em.posePaper.get();
  const BaseNet* baseOurs = em.baseOurs.get();
  const BaseNet* basePaper = em.basePaper.get();
  const RouteNet* routeNoScene = em.routeNoScene;
  const PoseNet* poseNoScene = em.poseNoScene;
  const RouteNet* routeTOnly = em.routeTOnly.get();
  const std::vector<std::string>& missing = em.missing;
  const TrainingData d = loadTrainingData(data);
  for (auto& m : missing) log("weights %s not in %s: its rows are left out", m.c_str(), models.c_str());
  const MotionBank bank = MotionBank::fromTrainingData(d, Split::Train);
  log("dataset %s: %zu segments, memory bank of %d training segments; models %s", data.c_str(), d.segments.size(), bank.size(),
      models.c_str());

  json J;
  J["dataset"] = data;
  J["models"] = models;
  J["missing_weights"] = missing;
  std::vector<Table> tables;

  // ---------------------------------------------------------------- Table 1: reconstruction
  Table t1{"table1", "Table 1 — reconstruction of held-out test segments (w/o opt)", "", {}, {}};
  Table t4gt;
  std::map<std::string, double> reconV2v;
  if (withRecon) {
    std::vector<int> segs = d.segmentIndices(Split::Test);
    if (reconLimit > 0 && int(segs.size()) > reconLimit) segs.resize(size_t(reconLimit));
    if (segs.empty()) throw Error("eval: " + data + " has no test-split segments");
    struct RM {
      std::string name;
      bool scene;
      const NetConfig* cfg;  // batch frame and points; null: canonical, 512
      std::function<nn::Tensor(const SegmentBatch&, nn::Rng&)> fn;
    };
    std::vector<RM> ms;
    ms.push_back({"linear interpolation", false, nullptr, [](const SegmentBatch& b, nn::Rng&) { return b.interp; }});
    if (routeTOnly)
      ms.push_back({"RouteNet(t)+PoseNet", true, &routeTOnly->config(),
                    [&](const SegmentBatch& b, nn::Rng&) { return predictSegments(*routeTOnly, *sm.poses[0], b); }});
    if (routeNoScene && poseNoScene)
      ms.push_back({"RouteNet(t+r)+PoseNet, no scene", false, &routeNoScene->config(),
                    [&](const SegmentBatch& b, nn::Rng&) { return predictSegments(*routeNoScene, *poseNoScene, b); }});
    if (routePaper && posePaper)
      ms.push_back({"RouteNet+PoseNet (paper variant)", true, &routePaper->config(),
                    [&](const SegmentBatch& b, nn::Rng&) { return predictSegments(*routePaper, *posePaper, b); }});
    if (basePaper)
      ms.push_back({"BaseNet (paper variant)", true, &basePaper->config(),
                    [&](const SegmentBatch& b, nn::Rng&) { return predictSegmentsBase(*basePaper, b); }});
    if (baseOurs)
      ms.push_back({"BaseNet", true, &baseOurs->config(), [&](const SegmentBatch& b, nn::Rng&) { return predictSegmentsBase(*baseOurs, b); }});
    ms.push_back({"Route+CVAE", true, &sm.routes[0]->config(),
                  [&](const SegmentBatch& b, nn::Rng& rng) { return predictRouteCvae(*sm.routes[0], *sm.cvae, b, rng); }});
    ms.push_back({"HSNMS-like retrieval", false, nullptr, [&](const SegmentBatch& b, nn::Rng&) { return retrieveSegments(bank, b); }});
    ms.push_back({"Ours w/o opt (RouteNet(t+r)+PoseNet)", true, &sm.routes[0]->config(),
                  [&](const SegmentBatch& b, nn::Rng&) { return predictSegments(sm.routeMembers(), sm.poseMembers(), b); }});
    t1.note = std::to_string(segs.size()) + " test segments of `" + fs::path(data).filename().string() +
              "`, ground-truth start and end bodies, 60 in-between frames. L1 ×100 of t (m), r (6D), p (pose-prior latent); MPJPE "
              "over the 22 body joints and MPVPE over every 4th vertex (mm); neighbour v2v (paper Table 4, cm). "
              "Weights: " + models + ".";
    t1.header = {"method", "scene", "transl", "orientation", "pose", "MPJPE", "MPVPE", "neighbour v2v"};
    BodyWorkspace ws = makeWorkspace(body);
    for (RM& m : ms) {
      const auto t0 = Clock::now();
      ReconMetrics rm;
      Stat v2v;
      nn::Rng rng(424242);
      for (size_t i = 0; i < segs.size(); i += 32) {
        std::vector<int> part(segs.begin() + long(i), segs.begin() + long(std::min(segs.size(), i + 32)));
        BatchOptions bo;
        bo.points = m.cfg ? m.cfg->points : 512;
        bo.world = m.cfg && m.cfg->variant == NetVariant::Paper;
        SegmentBatch b;
        makeSegmentBatch(d, part, body, bo, nullptr, b);
        const nn::Tensor pred = m.fn(b, rng);
        accumulateRecon(body, prior, b, pred, rm);
        // neighbour v2v: input start vs first generated frame, last generated frame vs input end
        auto verts = [&](const float* v, const float* beta) {
          bodyForward(body, bodyParamsOf(v, prior, Eigen::Map<const Eigen::Matrix<float, kBetas, 1>>(beta)), ws, ForwardOptions{true});
          return Points(ws.vertices);
        };
        for (int s = 0; s < b.size(); ++s) {
          const float* beta = b.beta.ptr() + size_t(s) * kBetas;
          const PointSeq q = {verts(b.start.ptr() + size_t(s) * kBodyVec, beta), verts(pred.ptr() + size_t(s) * kSegT * kBodyVec, beta),
                              verts(pred.ptr() + (size_t(s) * kSegT + kSegT - 1) * kBodyVec, beta),
                              verts(b.end.ptr() + size_t(s) * kBodyVec, beta)};
          v2v.add(neighbourV2vX100(q));
        }
      }
      finishRecon(rm);
      reconV2v[m.name] = v2v.mean();
      t1.rows.push_back({m.name, m.scene ? "✓" : "×", formatFixed(rm.l1t, 2), formatFixed(rm.l1r, 2), formatFixed(rm.l1p, 2), formatFixed(rm.mpjpeMm, 1),
                         formatFixed(rm.mpvpeMm, 1), formatFixed(v2v.mean(), 2)});
      J["recon"][m.name] = {{"segments", rm.segments}, {"l1_t_x100", rm.l1t}, {"l1_r_x100", rm.l1r}, {"l1_p_x100", rm.l1p},
                            {"mpjpe_mm", rm.mpjpeMm}, {"mpvpe_mm", rm.mpvpeMm}, {"neighbour_v2v_cm", v2v.mean()}};
      log("table 1: %-38s MPJPE %6.1f mm  v2v %5.2f cm  (%.1f s)", m.name.c_str(), rm.mpjpeMm, v2v.mean(), since(t0));
    }
    tables.push_back(t1);
  }

  // ---------------------------------------------------------------- scenes and cases
  const std::vector<EvalScene> scenes =
      loadEvalScenes(scenesDir, rooms, roomSeed, [&](const std::string& name, double sec) { log("scene %s prepared (%.1f s)", name.c_str(), sec); });
  const std::vector<EvalCase> cases = selectEvalCases(makeEvalCases(scenes, walkCases, 1), lengths, limit);
  if (cases.empty()) throw Error("eval: no start/end pairs could be planned in the scenes");
  log("%zu long-term cases in %zu scenes", cases.size(), scenes.size());

  const std::vector<EvalMethod> lms = evalMethods(em, bank, methodKeys);
  const int nOpt = withOpt ? 2 : 1;

  // jobs: long-term runs, then the diversity runs
  struct Job {
    int c = 0, m = 0, opt = 0;
    std::uint64_t seed = 1;
    int apd = -1;  // APD case index, or −1
    RunScores r;
    PointSeq joints;  // for APD
    std::string png;  // example top view
  };
  std::vector<Job> jobs;
  for (int c = 0; c < int(cases.size()); ++c)
    for (int m = 0; m < int(lms.size()); ++m)
      for (int o = 0; o < nOpt; ++o) {
        Job j;
        j.c = c, j.m = m, j.opt = o, j.seed = cases[size_t(c)].seed;
        jobs.push_back(j);
      }
  std::vector<int> apdCaseIdx;  // first apdCases walk cases of 4 s (else any walk)
  for (int pass = 0; pass < 2; ++pass)
    for (int c = 0; c < int(cases.size()) && int(apdCaseIdx.size()) < apdCases; ++c)
      if (cases[size_t(c)].action == EndAction::Walk && (pass == 1 || cases[size_t(c)].segments == 2) &&
          std::find(apdCaseIdx.begin(), apdCaseIdx.end(), c) == apdCaseIdx.end())
        apdCaseIdx.push_back(c);
  std::vector<int> apdMethods;
  for (int m = 0; m < int(lms.size()); ++m)
    if (lms[size_t(m)].key == "ours" || lms[size_t(m)].key == "linear" || lms[size_t(m)].key == "route_cvae" ||
        lms[size_t(m)].key == "hsnms" || lms[size_t(m)].key == "basenet" || lms[size_t(m)].key == "ours_mm")
      apdMethods.push_back(m);
  for (size_t ai = 0; ai < apdCaseIdx.size(); ++ai)
    for (int m : apdMethods)
      for (int k = 0; k < apdSeeds; ++k) {
        Job j;
        j.c = apdCaseIdx[ai], j.m = m, j.opt = 0, j.seed = 1000 + std::uint64_t(k), j.apd = int(ai);
        jobs.push_back(j);
      }
  // example top views: the first case of each length, ours and two baselines, with optimization
  std::map<int, bool> exampleCase;
  {
    std::map<int, bool> lenSeen;
    for (int c = 0; c < int(cases.size()); ++c)
      if (!lenSeen[cases[size_t(c)].segments]) lenSeen[cases[size_t(c)].segments] = true, exampleCase[c] = true;
  }
  auto isExample = [&](const Job& j) {
    const std::string& k = lms[size_t(j.m)].key;
    return j.apd < 0 && exampleCase.count(j.c) && j.opt == nOpt - 1 && (k == "ours" || k == "ours_mm" || k == "linear" || k == "hsnms");
  };
  log("%zu synthesis runs (%zu methods x %s x %zu cases + %zu diversity runs) on %d threads", jobs.size(), lms.size(),
      withOpt ? "w/o + w/ opt" : "w/o opt", cases.size(), apdCaseIdx.size() * apdMethods.size() * size_t(apdSeeds), threads);

  std::atomic<int> next{0}, done{0};
  std::mutex mu;
  auto worker = [&]() {
    for (;;) {
      const int ji = next++;
      if (ji >= int(jobs.size())) return;
      Job& j = jobs[size_t(ji)];
      const EvalCase& c = cases[size_t(j.c)];
      const EvalScene& sc = scenes[size_t(c.scene)];
      SynthesisRequest rq;
      rq.start = c.start, rq.end = c.end, rq.action = c.action, rq.seed = j.seed;
      rq.optimize = j.opt == 1;
      rq.locomotion = lms[size_t(j.m)].locomotion;
      const auto t0 = Clock::now();
      try {
        const SynthesisResult res = synthesizeWith(sm, sc.ps, body, rq, lms[size_t(j.m)].seg);
        j.r = scoreRun(body, sc.ps, rq, res);
        if (j.apd >= 0) j.joints = poseMotion(body, res.motion, false).joints;
        if (isExample(j)) j.png = base64(encodePng(renderSynthesisTopView(sc.ps, res, 40.f)));
      } catch (const Error& e) {
        j.r.ok = false, j.r.error = e.what();
      }
      j.r.seconds = since(t0);
      const int k = ++done;
      std::lock_guard<std::mutex> g(mu);
      if (!j.r.ok)
        log("[%d/%zu] %s | %s%s: FAILED: %s", k, jobs.size(), c.label.c_str(), lms[size_t(j.m)].name.c_str(), j.opt ? " w/ opt" : "",
            j.r.error.c_str());
      else
        log("[%d/%zu] %s | %s%s%s: non-coll %.4f contact %.2f skate %.3f goal %.2f m (%.1f s)", k, jobs.size(), c.label.c_str(),
            lms[size_t(j.m)].name.c_str(), j.opt ? " w/ opt" : "", j.apd >= 0 ? " (APD seed)" : "", j.r.nonCollision, j.r.contact,
            j.r.skate, j.r.goal, j.r.seconds);
    }
  };
  {
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t) pool.emplace_back(worker);
    for (auto& t : pool) t.join();
  }

  // ---------------------------------------------------------------- aggregate
  struct Agg {
    Stat nc, ct, pm, px, sk, jk, gl, v2v, sit, sec;
    int failed = 0;
    void add(const RunScores& r) {
      if (!r.ok) { ++failed; return; }
      nc.add(100 * r.nonCollision), ct.add(100 * r.contact), pm.add(r.penMean), px.add(r.penMax), sk.add(r.skate), jk.add(r.jerk);
      gl.add(r.goal), v2v.add(r.v2v), sec.add(r.seconds);
      if (r.sit >= 0) sit.add(100.0 * r.sit);
    }
  };
  // key: method, opt, group ("all", "rooms", "generated", "2s", "4s", "6s")
  std::map<std::tuple<int, int, std::string>, Agg> agg;
  std::string runsCsv = "case,scene,group,action,seconds,start_x,start_z,end_x,end_z,seed,method,opt,ok,non_collision,contact,"
                        "penetration_mean,penetration_max,foot_skate_mps,jerk,goal_m,sit,neighbour_v2v_cm,frames,run_s,error\n";
  for (const Job& j : jobs) {
    if (j.apd >= 0) continue;
    const EvalCase& c = cases[size_t(j.c)];
    const std::string grp = scenes[size_t(c.scene)].group;
    for (const std::string& g : {std::string("all"), grp, std::to_string(2 * c.segments) + "s"}) agg[{j.m, j.opt, g}].add(j.r);
    char b[1024];
    std::snprintf(b, sizeof b, "%d,%s,%s,%s,%d,%.3f,%.3f,%.3f,%.3f,%llu,%s,%d,%d,%.6f,%.6f,%.6f,%.6f,%.6f,%.4f,%.4f,%d,%.4f,%d,%.2f,\"%s\"\n",
                  j.c, scenes[size_t(c.scene)].name.c_str(), grp.c_str(), evalCaseKind(c), 2 * c.segments, c.start.x(), c.start.y(),
                  c.end.x(), c.end.y(), (unsigned long long)j.seed, lms[size_t(j.m)].key.c_str(), j.opt, j.r.ok ? 1 : 0,
                  j.r.nonCollision, j.r.contact, j.r.penMean, j.r.penMax, j.r.skate, j.r.jerk, j.r.goal, j.r.sit, j.r.v2v, j.r.frames,
                  j.r.seconds, j.r.error.c_str());
    runsCsv += b;
  }
  auto label = [&](int m, int o) { return lms[size_t(m)].name + (o ? " w/ opt" : " w/o opt"); };
  const int nRooms = int(std::count_if(cases.begin(), cases.end(), [&](const EvalCase& c) { return scenes[size_t(c.scene)].group == "rooms"; }));
  const int nGen = int(cases.size()) - nRooms;

  Table t2{"table2", "Table 2 — in-scene scores of the long-term runs (%)",
           "Mean over " + std::to_string(nRooms) + " runs in the GLB rooms (PROX's place) and " + std::to_string(nGen) +
               " in generated rooms with unseen seeds (MP3D's place); 2, 4 and 6 s together. Non-collision: mean fraction of "
               "vertices with SDF ≥ 0; contact: frames with a vertex within 1 cm of the scene.",
           {"method", "scene", "non-collision rooms", "non-collision generated", "contact rooms", "contact generated"}, {}};
  for (int o = 0; o < nOpt; ++o)
    for (int m = 0; m < int(lms.size()); ++m) {
      const Agg& r = agg[{m, o, "rooms"}];
      const Agg& g = agg[{m, o, "generated"}];
      t2.rows.push_back({label(m, o), lms[size_t(m)].scene ? "✓" : "×", formatFixed(r.nc.mean(), 2), formatFixed(g.nc.mean(), 2), formatFixed(r.ct.mean(), 2),
                         formatFixed(g.ct.mean(), 2)});
    }
  Table t3{"table3", "Table 3 — long-term motion of 2, 4 and 6 seconds, automatic scores (mean ± sd over runs)",
           "In place of the paper's human study: per length, non-collision (%), contact (%), penetration mean (Σ|SDF<0| per frame, m), "
           "foot skating (m/s), jerk (m/s³), goal error (m), sit success (% of sit runs). All scenes.",
           {"method"}, {}};
  const char* lens[] = {"2s", "4s", "6s"};
  for (const char* L : lens)
    for (const char* c : {"non-coll", "contact", "penetration", "skate", "jerk", "goal", "sit"}) t3.header.push_back(std::string(L) + " " + c);
  for (int o = 0; o < nOpt; ++o)
    for (int m = 0; m < int(lms.size()); ++m) {
      std::vector<std::string> row = {label(m, o)};
      for (const char* L : lens) {
        const Agg& x = agg[{m, o, L}];
        row.push_back(pm(x.nc.mean(), x.nc.sd(), 2));
        row.push_back(pm(x.ct.mean(), x.ct.sd(), 1));
        row.push_back(pm(x.pm.mean(), x.pm.sd(), 3));
        row.push_back(pm(x.sk.mean(), x.sk.sd(), 3));
        row.push_back(pm(x.jk.mean(), x.jk.sd(), 1));
        row.push_back(pm(x.gl.mean(), x.gl.sd(), 2));
        row.push_back(x.sit.n ? formatFixed(x.sit.mean(), 0) + " (" + std::to_string(x.sit.n) + ")" : "–");
      }
      t3.rows.push_back(row);
    }
  Table t4{"table4", "Table 4 — neighbour v2v distance (cm)",
           "Long-term runs: mean over every segment of ½(|first in-between − start body| + |last in-between − end body|) over the "
           "vertices, w/ and w/o opt. Test split: the same with the ground-truth start and end bodies (Table 1's column).",
           {"method", "w/ opt", "w/o opt", "test split, GT start/end"}, {}};
  std::map<std::string, std::string> reconName = {{"linear", "linear interpolation"}, {"route_cvae", "Route+CVAE"},
                                                  {"hsnms", "HSNMS-like retrieval"}, {"basenet", "BaseNet"},
                                                  {"ours_noscene", "RouteNet(t+r)+PoseNet, no scene"},
                                                  {"ours_tonly", "RouteNet(t)+PoseNet"}, {"paper", "RouteNet+PoseNet (paper variant)"},
                                                  {"ours", "Ours w/o opt (RouteNet(t+r)+PoseNet)"}};
  for (int m = 0; m < int(lms.size()); ++m) {
    const auto it = reconV2v.find(reconName[lms[size_t(m)].key]);
    t4.rows.push_back({lms[size_t(m)].name, withOpt ? formatFixed(agg[{m, 1, "all"}].v2v.mean(), 2) : "–", formatFixed(agg[{m, 0, "all"}].v2v.mean(), 2),
                       it == reconV2v.end() ? "–" : formatFixed(it->second, 2)});
  }
  Table td{"diversity", "Diversity — APD over " + std::to_string(apdSeeds) + " seeds (m, w/o opt)",
           std::to_string(apdCaseIdx.size()) + " walk cases; per case the mean over seed pairs of the mean per-joint distance (22 body "
           "joints, every frame, over the frames all seeds have); the seed changes the CVAE sub-goal bodies (and Route+CVAE's latent; for Ours + motion matching the walking speed and the first matched frame).",
           {"method", "APD mean", "APD sd over cases"}, {}};
  for (int m : apdMethods) {
    Stat s;
    for (size_t ai = 0; ai < apdCaseIdx.size(); ++ai) {
      std::vector<PointSeq> samples;
      for (const Job& j : jobs)
        if (j.apd == int(ai) && j.m == m && j.r.ok) {
          PointSeq q;
          for (const Points& p : j.joints) q.push_back(p.topRows(kMetricBodyJoints));
          samples.push_back(std::move(q));
        }
      // motion-matched walks of different seeds differ in length: the common first frames count
      size_t shortest = SIZE_MAX;
      for (const PointSeq& q : samples) shortest = std::min(shortest, q.size());
      for (PointSeq& q : samples) q.resize(shortest);
      if (samples.size() >= 2 && shortest > 0) s.add(apdM(samples));
    }
    td.rows.push_back({lms[size_t(m)].name, formatFixed(s.mean(), 3), formatFixed(s.sd(), 3)});
  }
  Table tall{"summary", "All metrics, all long-term runs (mean)", "Failed runs are counted in the last column and left out of the means.",
             {"method", "non-coll %", "contact %", "pen. mean", "pen. max", "skate m/s", "jerk m/s³", "goal m", "sit %", "v2v cm", "s/run",
              "failed"},
             {}};
  for (int o = 0; o < nOpt; ++o)
    for (int m = 0; m < int(lms.size()); ++m) {
      const Agg& x = agg[{m, o, "all"}];
      tall.rows.push_back({label(m, o), formatFixed(x.nc.mean(), 2), formatFixed(x.ct.mean(), 2), formatFixed(x.pm.mean(), 3), formatFixed(x.px.mean(), 3),
                           formatFixed(x.sk.mean(), 3), formatFixed(x.jk.mean(), 1), formatFixed(x.gl.mean(), 3), x.sit.n ? formatFixed(x.sit.mean(), 0) : "–",
                           formatFixed(x.v2v.mean(), 2), formatFixed(x.sec.mean(), 1), std::to_string(x.failed)});
    }
  // Acceptance check: ours w/ opt against every other method/opt row on non-collision,
  // contact, foot skating (all runs) and MPJPE (Table 1, w/o opt: the test split has no mesh scene).
  Table tacc{"acceptance", "Acceptance check — Ours w/ opt against every baseline",
             "Within noise: the difference is at most 2 standard errors (sd/√n of both means combined). MPJPE compares the "
             "networks w/o opt on the test split (Table 1; reconstruction is not optimized).",
             {"metric", "Ours w/ opt", "best other", "its value", "verdict", "worse than"}, {}};
  {
    int ours = -1;
    for (int m = 0; m < int(lms.size()); ++m)
      if (lms[size_t(m)].key == "ours") ours = m;
    struct Crit {
      const char* name;
      Stat Agg::*f;
      bool higher;
    };
    const Crit crits[] = {{"non-collision %", &Agg::nc, true}, {"contact %", &Agg::ct, true}, {"foot skating m/s", &Agg::sk, false}};
    if (ours >= 0 && withOpt)
      for (const Crit& c : crits) {
        const Stat& so = agg[{ours, 1, "all"}].*(c.f);
        std::string bestName, worse;
        double bestV = std::nan("");
        bool beaten = false;
        for (int o = 0; o < nOpt; ++o)
          for (int m = 0; m < int(lms.size()); ++m) {
            if (m == ours && o == 1) continue;
            const Stat& sb = agg[{m, o, "all"}].*(c.f);
            if (!sb.n || !so.n) continue;
            const double v = sb.mean();
            if (!std::isfinite(bestV) || (c.higher ? v > bestV : v < bestV)) bestV = v, bestName = label(m, o);
            const double se = std::sqrt(so.sd() * so.sd() / so.n + sb.sd() * sb.sd() / sb.n);
            const double better = c.higher ? v - so.mean() : so.mean() - v;  // > 0: the other is better
            if (better > 2 * se + 1e-12) beaten = true, worse += (worse.empty() ? "" : "; ") + label(m, o) + " (" + formatFixed(v, 3) + ")";
          }
        const bool best = std::isfinite(bestV) && (c.higher ? so.mean() >= bestV : so.mean() <= bestV);
        tacc.rows.push_back({c.name, formatFixed(so.mean(), 3), bestName, formatFixed(bestV, 3), best ? "best" : beaten ? "worse (beyond noise)" : "within noise",
                             worse.empty() ? "–" : worse});
      }
    if (withRecon && J.contains("recon")) {
      const std::string on = "Ours w/o opt (RouteNet(t+r)+PoseNet)";
      if (J["recon"].contains(on)) {
        const double vo = J["recon"][on]["mpjpe_mm"].get<double>();
        std::string bestName, worse;
        double bestV = std::nan("");
        for (auto it = J["recon"].begin(); it != J["recon"].end(); ++it) {
          if (it.key() == on) continue;
          const double v = it.value()["mpjpe_mm"].get<double>();
          if (!std::isfinite(bestV) || v < bestV) bestV = v, bestName = it.key();
          if (v < vo) worse += (worse.empty() ? "" : "; ") + it.key() + " (" + formatFixed(v, 1) + ")";
        }
        tacc.rows.push_back({"MPJPE mm (test split)", formatFixed(vo, 1), bestName, formatFixed(bestV, 1), worse.empty() ? "best" : "worse", worse.empty() ? "–" : worse});
      }
    }
  }
  tables.push_back(t2);
  tables.push_back(t3);
  tables.push_back(t4);
  tables.push_back(td);
  tables.push_back(tall);
  tables.push_back(tacc);

  const double elapsed = since(T0);
  int failedRuns = 0;
  for (const Job& j : jobs) failedRuns += j.r.ok ? 0 : 1;

  // ---------------------------------------------------------------- write
  char head[512];
  std::snprintf(head, sizeof head,
                "%zu scenes, %zu long-term cases, %zu synthesis runs (%d failed), %d threads; elapsed %.1f s. Weights: %s. Dataset: %s.",
                scenes.size(), cases.size(), jobs.size(), failedRuns, threads, elapsed, models.c_str(), data.c_str());
  std::string md = "# longmotion evaluation\n\n" + std::string(head) + "\n\nDefinitions: docs/metrics.md (metrics), docs/eval.md "
                   "(baselines, cases). Missing weights: " + (missing.empty() ? std::string("none") : [&] {
                     std::string s;
                     for (auto& m : missing) s += (s.empty() ? "" : ", ") + m;
                     return s;
                   }()) + ".\n\n";
  for (const Table& t : tables) md += t.markdown();
  fs::create_directories(out);
  writeFileAtomic(out + "/eval.md", md);
  for (const Table& t : tables) writeFileAtomic(out + "/" + t.id + ".csv", t.csv());
  writeFileAtomic(out + "/runs.csv", runsCsv);

  std::string html = "<!doctype html><html><head><meta charset='utf-8'><title>longmotion evaluation</title><style>"
                     "body{font-family:sans-serif;max-width:1200px;margin:20px auto;color:#222}table{border-collapse:collapse;"
                     "font-size:12px;margin:8px 0}td,th{border:1px solid #ccc;padding:3px 6px}td.n{text-align:right}"
                     "th{background:#f3f3f3}figure{display:inline-block;margin:6px}figcaption{font-size:12px}</style></head><body>"
                     "<h1>longmotion evaluation</h1><p>" + htmlEscape(head) + "</p>";
  for (const Table& t : tables) html += t.html();
  html += "<h2>Per-metric bars (all long-term runs)</h2>";
  std::vector<std::string> groups;
  for (auto& m : lms) groups.push_back(m.name);
  const std::vector<std::string> series = withOpt ? std::vector<std::string>{"w/o opt", "w/ opt"} : std::vector<std::string>{"w/o opt"};
  struct Bar {
    const char* title;
    const char* unit;
    Stat Agg::*f;
  };
  const Bar bars[] = {{"non-collision", "%", &Agg::nc},   {"contact", "%", &Agg::ct},        {"penetration mean", "m", &Agg::pm},
                      {"penetration max", "m", &Agg::px}, {"foot skating", "m/s", &Agg::sk},  {"jerk", "m/s³", &Agg::jk},
                      {"goal error", "m", &Agg::gl},      {"neighbour v2v", "cm", &Agg::v2v}, {"sit success", "%", &Agg::sit}};
  for (const Bar& b : bars) {
    std::vector<std::vector<double>> v(lms.size());
    for (int m = 0; m < int(lms.size()); ++m)
      for (int o = 0; o < nOpt; ++o) v[size_t(m)].push_back((agg[{m, o, "all"}].*(b.f)).mean());
    html += "<div>" + svgBars(b.title, b.unit, groups, series, v) + "</div>";
  }
  html += "<h2>Example trajectories (top view, w/ opt)</h2><p>Blue: planned route; red: pelvis; black: sub-goals; green: start; "
          "magenta: end.</p>";
  for (const Job& j : jobs)
    if (!j.png.empty())
      html += "<figure><img src='data:image/png;base64," + j.png + "'><figcaption>" + htmlEscape(cases[size_t(j.c)].label + " — " +
              lms[size_t(j.m)].name) + "</figcaption></figure>";
  html += "</body></html>\n";
  writeFileAtomic(out + "/report.html", html);

  J["elapsed_s"] = elapsed;
  J["threads"] = threads;
  J["scenes"] = json::array();
  for (auto& s : scenes) J["scenes"].push_back({{"name", s.name}, {"group", s.group}});
  J["cases"] = json::array();
  for (auto& c : cases)
    J["cases"].push_back({{"label", c.label}, {"scene", scenes[size_t(c.scene)].name}, {"action", evalCaseKind(c)}, {"seconds", 2 * c.segments},
                          {"start", {c.start.x(), c.start.y()}}, {"end", {c.end.x(), c.end.y()}}, {"seed", c.seed}});
  J["tables"] = json::array();
  for (auto& t : tables) J["tables"].push_back(t.toJson());
  J["runs"] = json::array();
  for (const Job& j : jobs) {
    if (j.apd >= 0) continue;
    json r = {{"case", j.c}, {"method", lms[size_t(j.m)].key}, {"opt", j.opt == 1}, {"ok", j.r.ok}, {"seconds", j.r.seconds}};
    if (j.r.ok) {
      r["non_collision"] = j.r.nonCollision, r["contact"] = j.r.contact, r["penetration_mean"] = j.r.penMean;
      r["penetration_max"] = j.r.penMax, r["foot_skate_mps"] = j.r.skate, r["jerk"] = j.r.jerk, r["goal_m"] = j.r.goal;
      if (j.r.sit >= 0) r["sit"] = j.r.sit == 1;
      if (std::isfinite(j.r.v2v)) r["neighbour_v2v_cm"] = j.r.v2v;
    } else {
      r["error"] = j.r.error;
    }
    J["runs"].push_back(r);
  }
  writeFileAtomic(out + "/eval.json", J.dump(1));
  log("wrote %s/eval.md, table*.csv, runs.csv, report.html, eval.json; elapsed %.1f s (%.1f min)", out.c_str(), elapsed, elapsed / 60);
  if (a.has("json")) std::printf("%s\n", J.dump().c_str());
  else std::printf("%selapsed %.1f s\n", md.c_str(), elapsed);
  return 0;
}

}  // namespace lm::cli
