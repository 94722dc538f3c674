// Batch generation: merging shard indexes and planning job lists (batch.h).
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <sstream>

#include <nlohmann/json.hpp>

#include "longmotion/atomic_write.h"
#include "longmotion/batch.h"
#include "longmotion/eval_cases.h"

namespace lm {

namespace {
namespace fs = std::filesystem;
using json = nlohmann::json;

// The sorted *.jsonl files of DIR/index.
std::vector<fs::path> indexFiles(const std::string& dir) {
  const fs::path idx = fs::path(dir) / "index";
  if (!fs::is_directory(idx)) throw Error(dir + ": no index folder (run longmotion batch --out " + dir + " first)");
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(idx))
    if (e.is_regular_file() && e.path().extension() == ".jsonl") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  if (files.empty()) throw Error(dir + ": index/ holds no shard index (*.jsonl)");
  return files;
}

// One record per line: an ok record with complete outputs wins over anything, else the last one.
// An ok record whose outputs are not complete counts as failed.
std::map<int, BatchRecord> chooseRecords(const std::string& dir, BatchMergeSummary& s) {
  std::map<int, BatchRecord> chosen;
  for (const fs::path& f : indexFiles(dir))
    for (BatchRecord& r : readBatchIndex(f.string(), &s.badLines)) {
      if (r.ok && !batchOutputsComplete(r, dir)) {
        r.ok = false;
        r.error = "outputs missing or incomplete (rerun the shard)";
      }
      auto it = chosen.find(r.line);
      if (it == chosen.end()) {
        chosen.emplace(r.line, std::move(r));
        continue;
      }
      ++s.duplicates;
      if (!it->second.ok || r.ok) it->second = std::move(r);
    }
  return chosen;
}

void summarize(const std::map<int, BatchRecord>& chosen, BatchMergeSummary& s) {
  std::map<std::string, std::pair<double, int>> sums;
  std::vector<BatchRecord> ok;
  for (const auto& [line, r] : chosen) {
    ++s.requests;
    const auto t = r.timings.find("total");
    if (t != r.timings.end()) s.computeSeconds += t->second;
    if (!r.ok) {
      ++s.failed;
      s.failures.push_back(r);
      continue;
    }
    ++s.ok;
    ok.push_back(r);
    for (const auto& [k, v] : r.metrics)
      if (std::isfinite(v)) sums[k].first += v, ++sums[k].second;
  }
  for (const auto& [k, v] : sums) s.metricMeans[k] = v.first / v.second;
  auto total = [](const BatchRecord& r) { return r.timings.count("total") ? r.timings.at("total") : 0.0; };
  std::stable_sort(ok.begin(), ok.end(), [&](const BatchRecord& a, const BatchRecord& b) { return total(a) > total(b); });
  ok.resize(std::min<size_t>(ok.size(), 5));
  s.slowest = ok;
}

json summaryJson(const BatchMergeSummary& s) {
  json j = {{"requests", s.requests}, {"ok", s.ok}, {"failed", s.failed}, {"duplicates", s.duplicates},
            {"bad_index_lines", s.badLines}, {"missing_lines", s.missing}, {"compute_s", s.computeSeconds},
            {"metric_means", s.metricMeans}};
  j["failures"] = json::array();
  for (const BatchRecord& r : s.failures) j["failures"].push_back({{"line", r.line}, {"id", r.id}, {"error", r.error}});
  j["slowest"] = json::array();
  for (const BatchRecord& r : s.slowest)
    j["slowest"].push_back({{"line", r.line}, {"id", r.id}, {"scene", r.scene}, {"total_s", r.timings.at("total")}});
  return j;
}

std::string summaryMarkdown(const BatchMergeSummary& s, const std::string& dir) {
  std::ostringstream m;
  m << "# Batch summary: " << dir << "\n\n"
    << "| requests | ok | failed | missing | compute (s) |\n|---|---|---|---|---|\n"
    << "| " << s.requests << " | " << s.ok << " | " << s.failed << " | " << s.missing.size() << " | " << formatFixed(s.computeSeconds, 1)
    << " |\n\n## Metric means (ok requests)\n\n| metric | mean |\n|---|---|\n";
  for (const auto& [k, v] : s.metricMeans) m << "| " << k << " | " << formatFixed(v, 4) << " |\n";
  m << "\n## Slowest requests\n\n| line | id | scene | total (s) |\n|---|---|---|---|\n";
  for (const BatchRecord& r : s.slowest)
    m << "| " << r.line << " | " << r.id << " | " << r.scene << " | " << formatFixed(r.timings.at("total"), 2) << " |\n";
  m << "\n## Failures\n\n";
  if (s.failures.empty()) m << "None.\n";
  for (const BatchRecord& r : s.failures) m << "- line " << r.line << (r.id.empty() ? "" : " (" + r.id + ")") << ": " << r.error << "\n";
  return m.str();
}

}  // namespace

BatchMergeSummary mergeBatch(const std::string& dir, const std::string& jobsPath) {
  BatchMergeSummary s;
  const std::map<int, BatchRecord> chosen = chooseRecords(dir, s);
  if (!jobsPath.empty())
    for (const BatchLine& l : readBatchLines(jobsPath))
      if (!chosen.count(l.line)) s.missing.push_back(l.line);
  summarize(chosen, s);
  std::string index;
  for (const auto& [line, r] : chosen) index += encodeBatchRecord(r) + "\n";
  writeFileAtomically((fs::path(dir) / "index.jsonl").string(), index);
  writeFileAtomically((fs::path(dir) / "summary.json").string(), summaryJson(s).dump(1) + "\n");
  writeFileAtomically((fs::path(dir) / "summary.md").string(), summaryMarkdown(s, dir));
  return s;
}

namespace {

// A scene name as an id part: characters outside [A-Za-z0-9._-] become '_', spaces go.
std::string idPart(const std::string& name) {
  std::string p;
  for (char c : name)
    if (c != ' ') p += std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-' ? c : '_';
  return p.substr(0, 60);
}

double r4(float x) { return std::round(double(x) * 1e4) / 1e4; }

}  // namespace

std::string planBatchJobs(const BatchPlanOptions& o, int* count) {
  if (o.scenesDir.empty() && o.rooms <= 0) throw Error("batch-plan: no scenes (give --scenes DIR and/or --rooms N)");
  if (o.walksPerLength < 0 || o.segments.empty()) throw Error("batch-plan: nothing to plan (no walks and no lengths)");
  const std::vector<EvalScene> scenes = loadEvalScenes(o.scenesDir.empty() ? "none" : o.scenesDir, o.rooms, int(o.roomSeed));
  std::map<std::string, std::string> fileOf;  // scene name (file stem) → path, as loadEvalScenes names them
  if (!o.scenesDir.empty())
    for (const auto& e : fs::directory_iterator(o.scenesDir))
      if (e.path().extension() == ".glb" || e.path().extension() == ".GLB") fileOf[e.path().stem().string()] = e.path().string();
  std::string text;
  int n = 0;
  for (const EvalCase& c : selectEvalCases(makeEvalCases(scenes, o.walksPerLength, o.seed), o.segments, 0)) {
    if (c.action == EndAction::Sit && !o.sits) continue;
    const EvalScene& sc = scenes[size_t(c.scene)];
    char id[128];
    std::snprintf(id, sizeof id, "%04d-%s-%s%ds", n, idPart(sc.name).c_str(), evalCaseKind(c), 2 * c.segments);
    json j = {{"id", id}};
    if (sc.group == "generated") j["room"] = o.roomSeed + std::uint64_t(c.scene - (int(scenes.size()) - o.rooms));
    else j["scene"] = fileOf.at(sc.name);
    j["start"] = {r4(c.start.x()), r4(c.start.y())};
    j["end"] = {r4(c.end.x()), r4(c.end.y())};
    if (c.action == EndAction::Sit) j["action"] = "sit";
    j["seed"] = c.seed;
    if (!o.outputs.empty()) j["outputs"] = batchOutputExtensions(parseBatchOutputs(o.outputs, "--outputs"));
    text += j.dump() + "\n";
    ++n;
  }
  if (n == 0) throw Error("batch-plan: no request could be planned (no walkable routes of those lengths, or --walks 0 and no seats)");
  if (count) *count = n;
  return text;
}

}  // namespace lm
