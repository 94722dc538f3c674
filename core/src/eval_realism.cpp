// The realism ruler on captured and synthesized motion (eval_realism.h, docs/eval.md "Realism").
#include "longmotion/eval_realism.h"
#include "longmotion/realism_encoder.h"

#include <algorithm>
#include <limits>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "longmotion/bvh.h"
#include "longmotion/metrics.h"
#include "longmotion/mocap_corpus.h"

namespace lm {

namespace {
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }


std::string num(double v) {
  if (!std::isfinite(v)) return "";
  char b[64];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

std::string plural(const std::string& category) {
  if (category == "walk") return "walks";
  if (category == "jump") return "jumps";
  if (category == "sit") return "sits";
  if (category == "turn") return "turns";
  if (category == "run") return "runs";
  if (category == "dance") return "dances";
  return category;
}

// The ruler's columns in the table: key, header, decimals; the ratio columns follow the metric
// they compare.
struct Col {
  const char* key;
  const char* header;
  int prec;
};
const Col kCols[] = {{"foot_skate_toe_mps", "toe skate m/s", 3}, {"contact_fraction", "contact %", 1},
                     {"swing_clearance_m", "clearance m", 3},    {"step_length_m", "step m", 3},
                     {"cadence_spm", "cadence /min", 1},         {"speed_mps", "speed m/s", 2},
                     {"knee_flexion_range_deg", "knee range °", 1}, {"pelvis_height_range_m", "pelvis range m", 3},
                     {"jerk_mps3", "jerk m/s³", 1}};

std::vector<std::string> extraKeys(const RealismTable& t) {
  std::vector<std::string> k;
  for (const RealismRow& r : t.rows)
    for (const auto& e : r.extra)
      if (std::find(k.begin(), k.end(), e.first) == k.end()) k.push_back(e.first);
  return k;
}

double extraOf(const RealismRow& r, const std::string& k) {
  const auto it = r.extra.find(k);
  return it == r.extra.end() ? std::nan("") : it->second;
}

}  // namespace

RealismRatios realismRatios(const RealismTable& t, const RealismRow& r) {
  RealismRatios q;
  const double n = std::nan("");
  q.skate = q.contactPts = q.clearance = n;
  if (t.reference < 0) return q;
  const GaitAverage& ref = t.rows[size_t(t.reference)].gait;
  const double rs = ref.mean("foot_skate_toe_mps"), rc = ref.mean("swing_clearance_m");
  if (rs > 0) q.skate = r.gait.mean("foot_skate_toe_mps") / rs;
  q.contactPts = 100.0 * (r.gait.mean("contact_fraction") - ref.mean("contact_fraction"));
  if (rc > 0) q.clearance = r.gait.mean("swing_clearance_m") / rc;
  return q;
}

std::string RealismTable::markdown() const {
  const std::vector<std::string> ex = extraKeys(*this);
  std::string s = "| row | motions | s |";
  for (const Col& c : kCols) {
    s += std::string(" ") + c.header + " |";
    if (std::string(c.key) == "foot_skate_toe_mps") s += " skate × mocap |";
    if (std::string(c.key) == "contact_fraction") s += " contact Δ pts |";
    if (std::string(c.key) == "swing_clearance_m") s += " clearance × mocap |";
  }
  for (const auto& k : ex) s += " " + k + " |";
  s += " failed |\n|---|";
  const size_t cols = 2 + std::size(kCols) + 3 + ex.size() + 1;
  for (size_t i = 0; i < cols; ++i) s += "---:|";
  s += "\n";
  for (const RealismRow& r : rows) {
    const RealismRatios q = realismRatios(*this, r);
    s += "| " + r.name + " | " + std::to_string(r.gait.motions) + " | " + formatFixed(r.gait.seconds, 0) + " |";
    for (const Col& c : kCols) {
      const std::string k = c.key;
      const double v = r.gait.mean(k);
      s += " " + (k == "contact_fraction" ? formatFixed(100 * v, c.prec) : formatFixed(v, c.prec)) + " |";
      if (k == "foot_skate_toe_mps") s += " " + formatFixed(q.skate, 2) + " |";
      if (k == "contact_fraction") s += " " + (std::isfinite(q.contactPts) ? (q.contactPts >= 0 ? "+" : "") + formatFixed(q.contactPts, 1) : "–") + " |";
      if (k == "swing_clearance_m") s += " " + formatFixed(q.clearance, 2) + " |";
    }
    for (const auto& k : ex) s += " " + formatFixed(extraOf(r, k), 3) + " |";
    s += " " + (r.source == "synthesis" ? std::to_string(r.failed) : std::string("–")) + " |\n";
  }
  return s;
}

std::string RealismTable::csv() const {
  const std::vector<std::string> ex = extraKeys(*this);
  std::vector<std::string> keys;
  for (const auto& f : gaitMetricFields(GaitMetrics{})) keys.push_back(f.first);
  auto q = [](const std::string& v) { return v.find_first_of(",\"") != std::string::npos ? "\"" + v + "\"" : v; };
  std::string s = "row,key,source,group,split,method,opt,setting,motions,seconds,clips,failed";
  for (const auto& k : keys) s += "," + k;
  s += ",skate_vs_mocap,contact_diff_pts_vs_mocap,clearance_vs_mocap";
  for (const auto& k : ex) s += "," + q(k);
  s += "\n";
  for (const RealismRow& r : rows) {
    const RealismRatios rr = realismRatios(*this, r);
    s += q(r.name) + "," + r.key + "," + r.source + "," + r.group + "," + r.split + "," + r.method + "," + (r.opt ? "1" : "0") + "," + r.setting + "," +
         std::to_string(r.gait.motions) + "," + num(r.gait.seconds) + "," + std::to_string(r.clips) + "," + std::to_string(r.failed);
    for (const auto& k : keys) s += "," + num(r.gait.mean(k));
    s += "," + num(rr.skate) + "," + num(rr.contactPts) + "," + num(rr.clearance);
    for (const auto& k : ex) s += "," + num(extraOf(r, k));
    s += "\n";
  }
  return s;
}

std::string RealismTable::json() const {
  using json = nlohmann::json;
  auto val = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  json j;
  j["reference"] = reference >= 0 ? json(rows[size_t(reference)].key) : json(nullptr);
  j["rows"] = json::array();
  for (const RealismRow& r : rows) {
    json o = {{"name", r.name}, {"key", r.key}, {"source", r.source}, {"group", r.group}, {"split", r.split}, {"method", r.method},
              {"opt", r.opt}, {"setting", r.setting}, {"motions", r.gait.motions}, {"seconds", r.gait.seconds}, {"clips", r.clips}, {"failed", r.failed}};
    o["metrics"] = json::object();
    o["defined"] = json::object();
    for (const auto& f : gaitMetricFields(GaitMetrics{})) {
      o["metrics"][f.first] = val(r.gait.mean(f.first));
      o["defined"][f.first] = r.gait.defined(f.first);
    }
    const RealismRatios q = realismRatios(*this, r);
    o["vs_reference"] = {{"foot_skate_toe_ratio", val(q.skate)}, {"contact_fraction_diff_pts", val(q.contactPts)},
                         {"swing_clearance_ratio", val(q.clearance)}};
    o["extra"] = json::object();
    for (const auto& e : r.extra) o["extra"][e.first] = val(e.second);
    j["rows"].push_back(o);
  }
  return j.dump();
}

std::vector<RealismRow> capturedRealismRows(const std::string& dataDir, const BodyModel& model, const std::vector<double>& lengthsSec,
                                            int limit, const std::function<void(const std::string&)>& progress) {
  const std::vector<MocapClipInfo> clips = listMocap(dataDir);
  std::vector<std::string> categories = {"walk", "turn", "jump", "sit", "get_up", "other"};
  for (const MocapClipInfo& c : clips)
    if (c.split == Split::Test && std::find(categories.begin(), categories.end(), c.category) == categories.end())
      categories.push_back(c.category);
  struct Group {
    RealismRow row;
    std::vector<const MocapClipInfo*> clips;
  };
  std::vector<Group> groups;
  auto addGroup = [&](Split split, const std::string& category) {
    Group g;
    for (const MocapClipInfo& c : clips)
      if (c.split == split && c.category == category && (limit == 0 || int(g.clips.size()) < limit)) g.clips.push_back(&c);
    if (g.clips.empty()) return;
    g.row.source = "mocap";
    g.row.group = category;
    g.row.split = splitName(split);
    g.row.key = "mocap_" + g.row.split + "_" + category;
    g.row.name = "motion capture, " + plural(category) + " (" + g.row.split + ")";
    groups.push_back(std::move(g));
  };
  for (const std::string& c : categories) addGroup(Split::Test, c);
  addGroup(Split::Train, "walk");

  BodyWorkspace ws = makeWorkspace(model);
  std::vector<RealismRow> rows;
  for (Group& g : groups) {
    for (const MocapClipInfo* c : g.clips) {
      const auto t0 = Clock::now();
      try {
        const Motion m = retargetBvh(loadBvh(c->path), model, RetargetOptions{}, nullptr, c->file);
        const FootRest rest = footRest(model, m.beta, ws);
        const PosedMotion pm = poseMotion(model, m, false);
        int pieces = 0;
        for (double L : lengthsSec) {  // non-overlapping pieces of round(L · fps) + 1 frames from the start
          const int step = int(std::lround(L * m.fps));
          for (int b = 0; step > 0 && b + step < int(pm.joints.size()); b += step + 1) {
            const std::vector<Points> piece(pm.joints.begin() + b, pm.joints.begin() + b + step + 1);
            g.row.gait.add(gaitMetrics(piece, m.fps, 0.f, rest));
            g.row.joints.push_back(piece);
            ++pieces;
          }
        }
        if (pieces > 0) ++g.row.clips;
        if (progress)
          progress("mocap " + g.row.split + " " + c->file + " (" + c->category + ", " + formatFixed(m.seconds(), 1) + " s): " +
                   std::to_string(pieces) + " pieces (" + formatFixed(since(t0), 2) + " s)");
      } catch (const Error& e) {
        if (progress) progress("mocap " + c->file + ": FAILED: " + e.what());
      }
    }
    rows.push_back(std::move(g.row));
  }
  return rows;
}

std::vector<RealismSetting> realismSettings(bool withOpt) {
  std::vector<RealismSetting> s = {{"noopt", "w/o opt", false, false}};
  if (withOpt) s.push_back({"opt_nolock", "w/ opt, no foot lock", true, false}), s.push_back({"opt", "w/ opt", true, true});
  return s;
}

std::vector<RealismRow> synthesizedRealismRows(const SynthesisModels& models, const std::vector<EvalMethod>& methods,
                                               const std::vector<EvalScene>& scenes, const std::vector<EvalCase>& cases,
                                               const BodyModel& body, const std::vector<RealismSetting>& settings, int threads,
                                               const std::function<void(const std::string&)>& progress) {
  struct Job {
    int c = 0, m = 0, opt = 0;  // opt: index into settings
    bool ok = false;
    GaitMetrics g;
    std::vector<Points> joints;  // floor at y = 0
  };
  const int nOpt = int(settings.size());
  std::vector<Job> jobs;
  for (int c = 0; c < int(cases.size()); ++c)
    for (int m = 0; m < int(methods.size()); ++m)
      for (int o = 0; o < nOpt; ++o) {
        Job j;
        j.c = c, j.m = m, j.opt = o;
        jobs.push_back(j);
      }
  std::atomic<int> next{0}, done{0};
  std::mutex mu;
  auto worker = [&]() {
    BodyWorkspace ws = makeWorkspace(body);
    for (;;) {
      const int ji = next++;
      if (ji >= int(jobs.size())) return;
      Job& j = jobs[size_t(ji)];
      const EvalCase& c = cases[size_t(j.c)];
      const EvalScene& sc = scenes[size_t(c.scene)];
      SynthesisRequest rq;
      rq.start = c.start, rq.end = c.end, rq.action = c.action, rq.seed = c.seed;
      rq.optimize = settings[size_t(j.opt)].optimize;
      rq.footLock = settings[size_t(j.opt)].footLock;
      rq.locomotion = methods[size_t(j.m)].locomotion;
      const auto t0 = Clock::now();
      std::string error;
      try {
        const SynthesisResult res = synthesizeWith(models, sc.ps, body, rq, methods[size_t(j.m)].seg);
        const PosedMotion pm = poseMotion(body, res.motion, false);
        j.g = gaitMetrics(pm.joints, res.motion.fps, sc.ps.sdf.floorY(), footRest(body, res.motion.beta, ws));
        j.joints = pm.joints;
        for (Points& p : j.joints) p.col(1).array() -= sc.ps.sdf.floorY();
        j.ok = true;
      } catch (const Error& e) {
        error = e.what();
      }
      const int k = ++done;
      if (!progress) continue;
      char b[512];
      if (j.ok)
        std::snprintf(b, sizeof b, "[%d/%zu] %s | %s %s: toe skate %.3f contact %.2f clearance %s step %s cadence %s (%.1f s)", k,
                      jobs.size(), c.label.c_str(), methods[size_t(j.m)].name.c_str(), settings[size_t(j.opt)].label.c_str(), j.g.footSkateToeMps,
                      j.g.contactFraction, formatFixed(j.g.swingClearanceM, 3).c_str(), formatFixed(j.g.stepLengthM, 2).c_str(),
                      formatFixed(j.g.cadenceSpm, 0).c_str(), since(t0));
      else
        std::snprintf(b, sizeof b, "[%d/%zu] %s | %s %s: FAILED: %s", k, jobs.size(), c.label.c_str(), methods[size_t(j.m)].name.c_str(),
                      settings[size_t(j.opt)].label.c_str(), error.c_str());
      std::lock_guard<std::mutex> g(mu);
      progress(b);
    }
  };
  {
    std::vector<std::thread> pool;
    for (int t = 0; t < std::max(1, threads); ++t) pool.emplace_back(worker);
    for (auto& t : pool) t.join();
  }
  std::vector<RealismRow> rows;
  for (int o = 0; o < nOpt; ++o)
    for (int m = 0; m < int(methods.size()); ++m)
      for (const char* kind : {"walk", "sit"}) {
        RealismRow r;
        r.source = "synthesis";
        r.group = kind;
        r.method = methods[size_t(m)].key;
        r.opt = settings[size_t(o)].optimize;
        r.setting = settings[size_t(o)].key;
        r.key = r.method + "_" + r.setting + "_" + kind;
        r.name = methods[size_t(m)].name + " " + settings[size_t(o)].label + ", " + kind + " cases";
        bool any = false;
        for (const Job& j : jobs) {
          if (j.m != m || j.opt != o || std::string(evalCaseKind(cases[size_t(j.c)])) != kind) continue;
          any = true;
          if (!j.ok) { ++r.failed; continue; }
          r.gait.add(j.g);
          r.joints.push_back(j.joints);
          ++r.clips;
        }
        if (any) rows.push_back(std::move(r));
      }
  return rows;
}

RealismTable makeRealismTable(std::vector<RealismRow> rows) {
  RealismTable t;
  t.rows = std::move(rows);
  for (size_t i = 0; i < t.rows.size(); ++i)
    if (t.rows[i].key == "mocap_test_walk") t.reference = int(i);
  return t;
}

void addRealismFid(RealismTable& t, const RealismEncoder& encoder, const std::map<std::string, RealismFidReference>& byGroup,
                   int stride) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (RealismRow& r : t.rows) {
    const auto it = byGroup.find(r.group);
    const Eigen::MatrixXd f = realismFeatures(encoder, r.joints, 30.f, 0.f, stride);
    const bool ok = it != byGroup.end() && f.rows() >= 2 && it->second.test.rows() >= 2;
    const double d = ok ? frechetDistance(f, it->second.test) : nan;
    r.extra["realism_fid"] = d;
    r.extra["fid_x_floor"] = ok && it->second.floor > 0 ? d / it->second.floor : nan;
  }
}

}  // namespace lm
