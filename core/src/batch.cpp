// Batch generation: shards, job lines and index records (batch.h).
#include "longmotion/batch.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

namespace lm {

namespace {
namespace fs = std::filesystem;
using json = nlohmann::json;

// A decimal integer in [0, limit]; nullopt for anything else (sign, spaces, overflow).
std::optional<long long> parseCount(const std::string& s, long long limit) {
  if (s.empty() || s.size() > 12) return std::nullopt;
  long long v = 0;
  for (char c : s) {
    if (c < '0' || c > '9') return std::nullopt;
    v = v * 10 + (c - '0');
  }
  if (v > limit) return std::nullopt;
  return v;
}

int envIndex(const char* name, const char* value) {
  const auto v = parseCount(value, kMaxBatchShards);
  if (!v) throw Error(std::string(name) + ": '" + value + "' is not a non-negative integer");
  return int(*v);
}

// A printable, shortened copy of untrusted text for an error message.
std::string shown(const std::string& s) {
  std::string q = s.substr(0, 40);
  for (char& c : q)
    if (static_cast<unsigned char>(c) < 32) c = '?';
  return "'" + q + (s.size() > 40 ? "...'" : "'");
}

}  // namespace

bool batchIdValid(const std::string& id) {
  if (id.empty() || id.size() > 100 || id[0] == '.') return false;
  for (char c : id)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '.' && c != '_' && c != '-') return false;
  return true;
}

BatchShard parseBatchShard(const std::string& spec, const std::string& what) {
  const size_t slash = spec.find('/');
  if (slash == std::string::npos) throw Error(what + ": " + shown(spec) + " is not I/N (e.g. 0/4)");
  const auto i = parseCount(spec.substr(0, slash), kMaxBatchShards), n = parseCount(spec.substr(slash + 1), kMaxBatchShards);
  if (!i || !n) throw Error(what + ": " + shown(spec) + " is not I/N with integers 0 <= I < N <= " + std::to_string(kMaxBatchShards));
  if (*n == 0) throw Error(what + ": " + shown(spec) + " has no shards (N must be at least 1)");
  if (*i >= *n) throw Error(what + ": " + shown(spec) + ": the index must be below the count (shards are 0..N-1)");
  return BatchShard{int(*i), int(*n)};
}

std::optional<BatchShard> batchShardFromEnvironment(const EnvLookup& env, int count) {
  struct Source {
    const char *index, *count;
  };
  const Source sources[] = {{"SLURM_ARRAY_TASK_ID", "SLURM_ARRAY_TASK_COUNT"}, {"JOB_COMPLETION_INDEX", nullptr},
                            {"AWS_BATCH_JOB_ARRAY_INDEX", nullptr}};
  for (const Source& s : sources) {
    const char* v = env(s.index);
    if (!v) continue;
    BatchShard sh;
    sh.index = envIndex(s.index, v);
    if (count > 0) {
      sh.count = count;
    } else if (const char* c = s.count ? env(s.count) : nullptr) {
      sh.count = envIndex(s.count, c);
    } else {
      throw Error(std::string(s.index) + " is set but the shard count is not: give --shards N");
    }
    if (sh.count < 1 || sh.index >= sh.count)
      throw Error(std::string(s.index) + "=" + std::to_string(sh.index) + " is not below the shard count " + std::to_string(sh.count) +
                  " (submit the array as 0..N-1, or give --shards N)");
    return sh;
  }
  return std::nullopt;
}

BatchShard resolveBatchShard(const std::string& spec, int count, const EnvLookup& env) {
  if (!spec.empty()) return parseBatchShard(spec, "--shard");
  if (const auto s = batchShardFromEnvironment(env, count)) return *s;
  if (count > 0)
    throw Error("--shards " + std::to_string(count) +
                " needs an array index in the environment (SLURM_ARRAY_TASK_ID, JOB_COMPLETION_INDEX or "
                "AWS_BATCH_JOB_ARRAY_INDEX); give --shard I/N otherwise");
  return BatchShard{};
}

bool batchLineInShard(std::size_t lineIndex, const BatchShard& shard) {
  return lineIndex % std::size_t(shard.count) == std::size_t(shard.index);
}

std::string batchShardName(const BatchShard& shard) { return std::to_string(shard.index) + "-of-" + std::to_string(shard.count); }

unsigned parseBatchOutputs(const std::string& list, const std::string& what) {
  unsigned out = 0;
  std::stringstream ss(list);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const std::vector<std::string> exts = batchOutputExtensions(kBatchGlb | kBatchJson | kBatchNpz | kBatchBvh);
    unsigned bit = 0;
    for (size_t k = 0; k < exts.size(); ++k)
      if (item == exts[k]) bit = 1u << k;
    if (!bit) throw Error(what + ": unknown output " + shown(item) + " (glb, json, npz, bvh)");
    out |= bit;
  }
  if (!out) throw Error(what + ": no output given (glb, json, npz, bvh)");
  return out;
}

std::vector<std::string> batchOutputExtensions(unsigned outputs) {
  std::vector<std::string> e;
  const char* names[] = {"glb", "json", "npz", "bvh"};
  for (unsigned k = 0; k < 4; ++k)
    if (outputs & (1u << k)) e.push_back(names[k]);
  return e;
}

std::vector<BatchLine> readBatchLines(const std::string& path) {
  if (fs::is_directory(path)) throw Error(path + ": is a directory, not a job list");
  std::ifstream f(path, std::ios::binary);
  if (!f) throw Error(path + ": cannot open file");
  std::vector<BatchLine> lines;
  std::string text;
  for (int n = 1; std::getline(f, text); ++n) {
    if (!text.empty() && text.back() == '\r') text.pop_back();
    if (text.size() > kMaxRequestBytes)
      throw Error(path + ":" + std::to_string(n) + ": longer than " + std::to_string(kMaxRequestBytes) + " bytes (not a job list?)");
    if (text.find_first_not_of(" \t") != std::string::npos) lines.push_back({n, text});
  }
  if (f.bad()) throw Error(path + ": cannot read file");
  return lines;
}

BatchJob parseBatchLine(const std::string& text, int line, const std::string& what, unsigned defaultOutputs) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception&) {
    parseRequestJson(text, what);  // throws the request parser's "invalid JSON: ..." message
    throw;
  }
  if (!j.is_object()) throw Error(what + ": a job line must be a JSON object, not " + std::string(j.type_name()));
  BatchJob job;
  job.line = line;
  if (!j.contains("id")) throw Error(what + ": id: missing (every line needs a unique \"id\")");
  if (!j["id"].is_string() || !batchIdValid(j["id"].get<std::string>()))
    throw Error(what + ": id: must be 1-100 characters of A-Z a-z 0-9 . _ - and not start with '.'");
  job.id = j["id"].get<std::string>();
  job.outputs = defaultOutputs;
  if (j.contains("outputs")) {
    const json& o = j["outputs"];
    if (!o.is_array() || o.empty()) throw Error(what + ": outputs: must be a non-empty array of \"glb\", \"json\", \"npz\", \"bvh\"");
    std::string list;
    for (const json& e : o) {
      if (!e.is_string()) throw Error(what + ": outputs: must be a non-empty array of \"glb\", \"json\", \"npz\", \"bvh\"");
      list += (list.empty() ? "" : ",") + e.get<std::string>();
    }
    job.outputs = parseBatchOutputs(list, what + ": outputs");
  }
  j.erase("id");
  j.erase("outputs");
  job.request = parseRequestJson(j.dump(), what);
  if (!job.request.scene && !job.request.room) throw Error(what + ": give one of scene or room");
  if (!job.request.hasStart || !job.request.hasEnd) throw Error(what + ": start and end are required");
  return job;
}

std::string encodeBatchRecord(const BatchRecord& r) {
  json j;
  j["line"] = r.line;
  j["id"] = r.id;
  j["status"] = r.ok ? "ok" : "failed";
  if (!r.ok) j["error"] = r.error;
  if (!r.scene.empty()) j["scene"] = r.scene;
  if (!r.action.empty()) j["action"] = r.action;
  j["scene_cached"] = r.sceneCached;
  j["metrics"] = json::object();
  for (const auto& [k, v] : r.metrics) j["metrics"][k] = std::isfinite(v) ? json(v) : json(nullptr);
  j["timings_s"] = json::object();
  for (const auto& [k, v] : r.timings) j["timings_s"][k] = v;
  j["files"] = json::object();
  for (const auto& [k, v] : r.files) j["files"][k] = v;
  return j.dump();
}

BatchRecord decodeBatchRecord(const std::string& text, const std::string& what) {
  BatchRecord r;
  try {
    const json j = json::parse(text);
    r.line = j.at("line").get<int>();
    r.id = j.at("id").get<std::string>();
    const std::string status = j.at("status").get<std::string>();
    if (status != "ok" && status != "failed") throw Error(what + ": status " + shown(status) + " is not ok or failed");
    r.ok = status == "ok";
    r.error = j.value("error", "");
    r.scene = j.value("scene", "");
    r.action = j.value("action", "");
    r.sceneCached = j.value("scene_cached", false);
    for (const auto& [k, v] : j.at("metrics").items()) r.metrics[k] = v.is_null() ? std::nan("") : v.get<double>();
    for (const auto& [k, v] : j.at("timings_s").items()) r.timings[k] = v.get<double>();
    for (const auto& [k, v] : j.at("files").items()) r.files[k] = v.get<std::uint64_t>();
  } catch (const json::exception& e) {
    throw Error(what + ": not an index record (" + std::string(e.what()).substr(0, 120) + ")");
  }
  if (r.line < 1) throw Error(what + ": line must be at least 1");
  return r;
}

std::vector<BatchRecord> readBatchIndex(const std::string& path, int* bad) {
  std::vector<BatchRecord> records;
  std::ifstream f(path, std::ios::binary);
  std::string text;
  for (int n = 1; f && std::getline(f, text); ++n) {
    if (text.empty()) continue;
    try {
      records.push_back(decodeBatchRecord(text, path + ":" + std::to_string(n)));
    } catch (const Error&) {
      if (bad) ++*bad;
    }
  }
  return records;
}

std::string batchOutputPath(const std::string& dir, const std::string& id, const std::string& ext) {
  return (fs::path(dir) / (id + "." + ext)).string();
}

bool batchOutputsComplete(const BatchRecord& r, const std::string& dir) {
  if (!r.ok || r.files.empty()) return false;
  for (const auto& [ext, bytes] : r.files) {
    std::error_code ec;
    const auto size = fs::file_size(batchOutputPath(dir, r.id, ext), ec);
    if (ec || size != bytes) return false;
  }
  return true;
}

}  // namespace lm
