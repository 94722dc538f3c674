// Batch generation: running one shard of a job list (batch.h, runBatch).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <future>
#include <memory>
#include <mutex>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>

#include "longmotion/atomic_write.h"
#include "longmotion/batch.h"
#include "longmotion/mannequin.h"
#include "longmotion/motion_export.h"
#include "longmotion/room_generator.h"
#include "longmotion/synthesizer.h"

namespace lm {

namespace {
namespace fs = std::filesystem;
using json = nlohmann::json;
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

using ScenePtr = std::shared_ptr<const PreparedScene>;

// Prepared scenes by key, the least recently used dropped beyond `capacity`. A scene being
// prepared is shared by every request that asks for it meanwhile (one preparation per key).
class SceneCache {
 public:
  explicit SceneCache(int capacity) : capacity_(capacity) {}

  // The scene of `key`, made by `make` on a miss; *hit says which, *seconds the time spent here.
  ScenePtr get(const std::string& key, const std::function<PreparedScene()>& make, bool* hit, double* seconds) {
    const auto t0 = Clock::now();
    if (capacity_ <= 0) {
      *hit = false;
      ++prepared_;
      ScenePtr s = std::make_shared<const PreparedScene>(make());
      *seconds = since(t0);
      return s;
    }
    std::promise<ScenePtr> made;
    std::shared_future<ScenePtr> f;
    {
      std::lock_guard<std::mutex> g(mu_);
      auto it = entries_.find(key);
      *hit = it != entries_.end();
      if (*hit) {
        it->second.used = ++clock_;
        f = it->second.scene;
      } else {
        f = made.get_future().share();
        entries_[key] = Entry{f, ++clock_};
        ++prepared_;
        evict();
      }
    }
    if (!*hit) {
      try {
        made.set_value(std::make_shared<const PreparedScene>(make()));
      } catch (...) {
        made.set_exception(std::current_exception());
      }
    }
    ScenePtr s = f.get();  // rethrows the preparation's error
    *seconds = since(t0);
    return s;
  }
  int prepared() const { return prepared_; }

 private:
  struct Entry {
    std::shared_future<ScenePtr> scene;
    std::uint64_t used = 0;
  };
  // Drops the least recently used ready entries while over capacity (caller holds mu_).
  void evict() {
    while (int(entries_.size()) > capacity_) {
      auto oldest = entries_.end();
      for (auto it = entries_.begin(); it != entries_.end(); ++it)
        if (it->second.scene.wait_for(std::chrono::seconds(0)) == std::future_status::ready &&
            (oldest == entries_.end() || it->second.used < oldest->second.used))
          oldest = it;
      if (oldest == entries_.end()) break;  // all still being prepared
      entries_.erase(oldest);
    }
  }
  int capacity_;
  std::mutex mu_;
  std::map<std::string, Entry> entries_;
  std::uint64_t clock_ = 0;
  std::atomic<int> prepared_{0};
};

// A shard's line, parsed up front: the job, or the message it failed with.
struct ShardLine {
  BatchLine src;
  std::optional<BatchJob> job;
  std::string error, id;
};

// Parses every line of the shard; ids must be unique over the whole list (a later line with an
// id in use fails).
std::vector<ShardLine> parseShardLines(const std::vector<BatchLine>& lines, const BatchRunOptions& o) {
  std::map<std::string, int> firstLine;
  std::map<int, std::string> idOf;  // the id of every line that has a string one
  for (const BatchLine& l : lines) {
    const json j = json::parse(l.text, nullptr, false);
    if (j.is_object() && j.contains("id") && j["id"].is_string()) {
      idOf[l.line] = j["id"].get<std::string>();
      firstLine.emplace(idOf[l.line], l.line);
    }
  }
  std::vector<ShardLine> out;
  for (const BatchLine& l : lines) {
    if (!batchLineInShard(std::size_t(l.line - 1), o.shard)) continue;
    ShardLine s;
    s.src = l;
    if (idOf.count(l.line) && batchIdValid(idOf[l.line])) s.id = idOf[l.line];
    const std::string what = o.jobsPath + ":" + std::to_string(l.line);
    try {
      BatchJob job = parseBatchLine(l.text, l.line, what, o.defaultOutputs);
      if (firstLine.at(job.id) != l.line)
        throw Error(what + ": id: '" + job.id + "' is already used by line " + std::to_string(firstLine.at(job.id)));
      s.job = std::move(job);
    } catch (const Error& e) {
      s.error = e.what();
    }
    out.push_back(std::move(s));
  }
  return out;
}

// Removes temporary files (<id>.<ext>.tmp<pid>, writeFileAtomically's names) that a killed run
// of these ids left in dir.
void removeLeftoverTemporaries(const std::string& dir, const std::set<std::string>& ids) {
  const std::vector<std::string> exts = batchOutputExtensions(kBatchGlb | kBatchJson | kBatchNpz | kBatchBvh);
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    const size_t tmp = name.rfind(".tmp");
    if (tmp == std::string::npos || tmp == 0 || name.find_first_not_of("0123456789", tmp + 4) != std::string::npos) continue;
    const size_t dot = name.rfind('.', tmp - 1);
    if (dot == std::string::npos || std::find(exts.begin(), exts.end(), name.substr(dot + 1, tmp - dot - 1)) == exts.end() ||
        !ids.count(name.substr(0, dot)))
      continue;
    std::error_code rm;
    fs::remove(e.path(), rm);
  }
}

// An earlier record of the line that needs no rerun: same id, the outputs the line asks for, all complete.
bool alreadyDone(const ShardLine& s, const std::map<int, BatchRecord>& before, const std::string& dir) {
  const auto it = before.find(s.src.line);
  if (!s.job || it == before.end() || it->second.id != s.id) return false;
  std::vector<std::string> exts;
  for (const auto& [ext, bytes] : it->second.files) exts.push_back(ext);
  std::vector<std::string> wanted = batchOutputExtensions(s.job->outputs);
  std::sort(wanted.begin(), wanted.end());
  return exts == wanted && batchOutputsComplete(it->second, dir);
}

// What every worker shares: the weights, the body, the scene cache.
struct ShardContext {
  const BatchRunOptions& o;
  SynthesisModels models;
  BodyModel body;
  SceneCache cache;
};

ScenePtr sceneOf(ShardContext& c, const RequestFile& rq, std::string& name, bool* hit, double* seconds) {
  PrepareOptions po;
  po.threads = 1;  // requests run side by side; one thread also keeps every run's bits the same
  std::string key;
  std::function<PreparedScene()> make;
  if (rq.room) {
    name = "room " + std::to_string(*rq.room);
    key = "room:" + std::to_string(*rq.room);
    make = [seed = *rq.room, po] {
      RoomOptions ro;
      ro.seed = seed;
      return prepareScene(generateRoom(ro).scene, po);
    };
  } else {
    name = *rq.scene;
    key = "file:" + fs::absolute(*rq.scene).lexically_normal().string() + "|" + rq.up + "|" + std::to_string(rq.scale);
    make = [path = *rq.scene, up = rq.up, scale = rq.scale, po] {
      ImportOptions io;
      io.up = up;
      io.scale = scale;
      return prepareScene(loadScene(path, io), po);
    };
  }
  return c.cache.get(key, make, hit, seconds);
}

// Writes the requested outputs; returns extension → bytes.
std::map<std::string, std::uint64_t> writeOutputs(const ShardContext& c, const BatchJob& job, const PreparedScene& ps,
                                                  const SynthesisResult& res, const json& metrics) {
  std::map<std::string, std::uint64_t> files;
  for (const std::string& ext : batchOutputExtensions(job.outputs)) {
    const std::string path = batchOutputPath(c.o.outDir, job.id, ext);
    if (ext == "glb") {
      MotionGlbOptions go;
      go.scene = &ps.scene;
      go.subgoalFrames = res.subgoalFrames;
      writeMotionGlb(path, c.body, res.motion, go);
    } else if (ext == "json") {
      MotionDocument doc;
      doc.motion = res.motion;
      doc.body = "longmotion mannequin";
      doc.subgoalFrames = res.subgoalFrames;
      doc.metrics = metrics;
      writeMotionJson(path, doc);
    } else if (ext == "npz") {
      writeAmassNpz(path, c.body, res.motion);
    } else {
      writeMotionBvh(path, c.body, res.motion);
    }
    files[ext] = fs::file_size(path);
  }
  return files;
}

// Synthesizes one parsed job into r (filled on success; throws lm::Error on failure).
void runJob(ShardContext& c, const BatchJob& job, BatchRecord& r) {
  const auto t0 = Clock::now();
  double prep = 0;
  const ScenePtr ps = sceneOf(c, job.request, r.scene, &r.sceneCached, &prep);
  const SynthesisRequest& rq = job.request.request;
  r.action = endActionName(rq.action);
  const SynthesisResult res = synthesize(c.models, *ps, c.body, rq);
  const SynthesisScores sc = scoreSynthesis(c.body, *ps, rq, res);
  json summary = json::parse(synthesisSummaryJson(r.scene, rq, res, sc));
  summary.erase("timings_s");  // the outputs stay the same on any machine; timings go to the index
  summary["model"] = netVariantName(c.o.variant);
  const auto tw = Clock::now();
  r.files = writeOutputs(c, job, *ps, res, summary);
  for (const auto& [k, v] : summary.items())
    if (v.is_number()) r.metrics[k] = v.get<double>();
    else if (v.is_boolean()) r.metrics[k] = v.get<bool>() ? 1 : 0;
  r.timings = {{"scene_prep", prep}, {"synthesize", res.seconds.total}, {"write", since(tw)}, {"total", since(t0)}};
  r.ok = true;
}

BatchRecord runLine(ShardContext& c, const ShardLine& s) {
  BatchRecord r;
  r.line = s.src.line;
  r.id = s.id;
  const auto t0 = Clock::now();
  try {
    if (!s.job) throw Error(s.error);
    runJob(c, *s.job, r);
  } catch (const Error& e) {
    r.ok = false;
    r.error = e.what();
  } catch (const std::bad_alloc&) {
    r.ok = false;
    r.error = "out of memory";
  } catch (const std::exception& e) {
    r.ok = false;
    r.error = std::string("internal: ") + e.what();
  }
  if (!r.ok) r.timings = {{"total", since(t0)}};
  return r;
}

// The shard index: rewritten with the records to keep, then appended to one line per request.
class IndexWriter {
 public:
  IndexWriter(const std::string& path, const std::vector<BatchRecord>& keep) : path_(path) {
    std::string text;
    for (const BatchRecord& r : keep) text += encodeBatchRecord(r) + "\n";
    writeFileAtomically(path, text);
    f_ = std::fopen(path.c_str(), "ab");
    if (!f_) throw Error(path + ": cannot open for appending");
  }
  ~IndexWriter() {
    if (f_) std::fclose(f_);
  }
  IndexWriter(const IndexWriter&) = delete;
  IndexWriter& operator=(const IndexWriter&) = delete;
  // One write per record, so a killed task leaves at most a torn last line.
  void append(const BatchRecord& r) {
    const std::string line = encodeBatchRecord(r) + "\n";
    if (std::fwrite(line.data(), 1, line.size(), f_) != line.size() || std::fflush(f_) != 0)
      throw Error(path_ + ": write failed");
  }

 private:
  std::string path_;
  std::FILE* f_ = nullptr;
};

}  // namespace

std::string formatBatchProgress(const BatchProgress& p) {
  const int ran = p.done - p.skipped;
  const double rate = p.elapsedSeconds > 0 ? ran / p.elapsedSeconds : 0;
  char eta[32] = "-";
  if (rate > 0) {
    const long s = std::lround((p.total - p.done) / rate);
    std::snprintf(eta, sizeof eta, "%ld:%02ld", s / 60, s % 60);
  }
  char b[160];
  std::snprintf(b, sizeof b, "%d/%d done (%d failed, %d skipped)  %.2f req/s  ETA %s", p.done, p.total, p.failed, p.skipped, rate, eta);
  return b;
}

BatchRunSummary runBatch(const BatchRunOptions& o, const std::function<void(const BatchProgress&)>& progress) {
  const auto t0 = Clock::now();
  const std::vector<ShardLine> lines = parseShardLines(readBatchLines(o.jobsPath), o);
  BatchRunSummary sum;
  sum.total = int(lines.size());
  sum.indexPath = (fs::path(o.outDir) / "index" / (batchShardName(o.shard) + ".jsonl")).string();
  // complete requests of an earlier run are kept and skipped
  std::map<int, BatchRecord> before;
  for (BatchRecord& r : readBatchIndex(sum.indexPath)) before[r.line] = std::move(r);
  std::vector<BatchRecord> keep;
  std::vector<const ShardLine*> todo;
  std::set<std::string> ids;
  for (const ShardLine& s : lines) {
    if (s.job) ids.insert(s.id);
    if (alreadyDone(s, before, o.outDir))
      keep.push_back(before.at(s.src.line));
    else
      todo.push_back(&s);
  }
  sum.skipped = sum.ok = int(keep.size());
  IndexWriter index(sum.indexPath, keep);
  removeLeftoverTemporaries(o.outDir, ids);
  BatchProgress prog;
  prog.total = sum.total;
  prog.done = prog.skipped = sum.skipped;
  if (todo.empty()) {
    sum.wallSeconds = since(t0);
    return sum;
  }
  ShardContext c{o, SynthesisModels::load(o.modelsDir, o.variant), buildMannequin(), SceneCache(o.sceneCache)};
  std::atomic<size_t> next{0};
  std::mutex mu;
  std::exception_ptr stop;  // an index write that failed: the shard cannot record its work
  const auto tRun = Clock::now();
  auto worker = [&] {
    for (size_t k; (k = next++) < todo.size();) {
      const BatchRecord r = runLine(c, *todo[k]);
      std::lock_guard<std::mutex> g(mu);
      try {
        index.append(r);
      } catch (const Error&) {
        stop = std::current_exception();
        next = todo.size();
        return;
      }
      ++prog.done;
      if (r.ok && !r.sceneCached) sum.scenePrepSeconds += r.timings.at("scene_prep");
      (r.ok ? sum.ok : sum.failed)++;
      prog.failed = sum.failed;
      sum.sceneCacheHits += r.ok && r.sceneCached;
      prog.elapsedSeconds = since(tRun);
      prog.last = r.id.empty() ? "line " + std::to_string(r.line) : r.id;
      if (progress) progress(prog);
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < std::max(1, std::min(o.threads, int(todo.size()))); ++t) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  if (stop) std::rethrow_exception(stop);
  sum.scenesPrepared = c.cache.prepared();
  sum.wallSeconds = since(t0);
  return sum;
}

}  // namespace lm
