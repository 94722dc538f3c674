// `longmotion batch`, `batch-merge` and `batch-plan`: many synthesis requests from a job list,
// sharded over an array-job engine (docs/batch.md). The work is in the core (batch.h).
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <nlohmann/json.hpp>

#include "cli.h"
#include "longmotion/batch.h"

namespace lm::cli {

namespace {
using json = nlohmann::json;

// Progress on stderr: redrawn in place on a terminal, else one line every 10 s and the last one
// (a cluster task's log file).
std::function<void(const BatchProgress&)> progressPrinter(const std::string& shard) {
  const bool tty = ::isatty(2);
  auto last = std::make_shared<double>(-1e9);
  return [tty, last, shard](const BatchProgress& p) {
    if (!tty && p.done < p.total && p.elapsedSeconds - *last < 10) return;
    *last = p.elapsedSeconds;
    std::fprintf(stderr, tty ? "\rbatch %s: %s   " : "batch %s: %s\n", shard.c_str(), formatBatchProgress(p).c_str());
    if (tty && p.done == p.total) std::fprintf(stderr, "\n");
  };
}

}  // namespace

int batchCmd(const std::vector<std::string>& argv) {
  if (!argv.empty() && (argv[0] == "--help" || argv[0] == "-h")) {
    std::printf(
        "usage: longmotion batch JOBS.jsonl --out DIR [--shard I/N | --shards N] [--threads T]\n"
        "         [--outputs glb,json,npz,bvh] [--scene-cache K] [--models DIR] [--model ours|paper] [--quiet] [--json]\n"
        "  Synthesizes every request of the job list (one JSON object per line: the synthesize --request\n"
        "  keys plus \"id\" and optionally \"outputs\") that belongs to shard I of N (0-based line number\n"
        "  mod N). Writes DIR/<id>.<ext> (default json) and one line per request to\n"
        "  DIR/index/I-of-N.jsonl (id, status, metrics, timings, error). A bad line fails alone; a rerun\n"
        "  skips the requests whose outputs are complete. Without --shard the shard comes from\n"
        "  SLURM_ARRAY_TASK_ID / SLURM_ARRAY_TASK_COUNT, JOB_COMPLETION_INDEX or AWS_BATCH_JOB_ARRAY_INDEX\n"
        "  (N from --shards for the last two), else the whole list. --scene-cache K: prepared scenes kept\n"
        "  in memory (default 4, 0 = none). Exit code 1 when a request failed, 2 for a bad command line.\n");
    return 0;
  }
  Args a(argv, {"quiet", "json"}, {"out", "shard", "shards", "threads", "outputs", "scene-cache", "models", "model"}, "batch");
  if (a.positional().size() != 1) throw Error("batch: give one job list (JOBS.jsonl)");
  if (!a.has("out")) throw Error("batch: --out DIR is required");
  BatchRunOptions o;
  o.jobsPath = a.positional()[0];
  o.outDir = a.get("out");
  o.shard = resolveBatchShard(a.get("shard"), a.integer("shards", 0, 1, kMaxBatchShards), [](const char* k) { return std::getenv(k); });
  o.threads = a.integer("threads", 1, 1, 64);
  if (a.has("outputs")) o.defaultOutputs = parseBatchOutputs(a.get("outputs"), "--outputs");
  o.sceneCache = a.integer("scene-cache", 4, 0, 1000);
  o.modelsDir = modelsDir(a);
  o.variant = parseNetVariant(a.get("model", "ours"), "--model");
  const std::string name = batchShardName(o.shard);
  const BatchRunSummary s = runBatch(o, a.has("quiet") || a.has("json") ? nullptr : progressPrinter(name));
  const int ran = s.ok + s.failed - s.skipped;
  const double perCoreSecond = s.wallSeconds > 0 ? (s.ok - s.skipped) / (s.wallSeconds * o.threads) : 0;
  if (a.has("json")) {
    json j = {{"shard", name}, {"requests", s.total}, {"ok", s.ok}, {"failed", s.failed}, {"skipped", s.skipped},
              {"scenes_prepared", s.scenesPrepared}, {"scene_cache_hits", s.sceneCacheHits}, {"scene_prep_s", s.scenePrepSeconds},
              {"wall_s", s.wallSeconds}, {"threads", o.threads}, {"requests_per_core_s", perCoreSecond}, {"index", s.indexPath}};
    std::printf("%s\n", j.dump().c_str());
  } else {
    std::printf("batch %s: %d requests: %d ok (%d skipped), %d failed; ran %d in %.1f s; %d scenes prepared (%.1f s), %d cache hits; "
                "%.2f requests per core-second -> %s\n",
                name.c_str(), s.total, s.ok, s.skipped, s.failed, ran, s.wallSeconds, s.scenesPrepared, s.scenePrepSeconds,
                s.sceneCacheHits, perCoreSecond, s.indexPath.c_str());
  }
  return s.failed > 0 ? 1 : 0;
}

int batchMergeCmd(const std::vector<std::string>& argv) {
  if (!argv.empty() && (argv[0] == "--help" || argv[0] == "-h")) {
    std::printf(
        "usage: longmotion batch-merge DIR [--jobs JOBS.jsonl] [--json]\n"
        "  Merges the shard indexes DIR/index/*.jsonl into DIR/index.jsonl (one record per job-list line,\n"
        "  in line order; an ok record with complete outputs wins) and writes DIR/summary.json and\n"
        "  DIR/summary.md: counts, failures, metric means, the slowest requests. --jobs also lists the\n"
        "  lines of the job list that have no record. Exit code 1 when a request failed or is missing.\n");
    return 0;
  }
  Args a(argv, {"json"}, {"jobs"}, "batch-merge");
  if (a.positional().size() != 1) throw Error("batch-merge: give one output folder (the batch --out DIR)");
  const std::string dir = a.positional()[0];
  const BatchMergeSummary s = mergeBatch(dir, a.get("jobs"));
  if (a.has("json")) {
    std::printf("%s\n", json({{"requests", s.requests}, {"ok", s.ok}, {"failed", s.failed}, {"missing", s.missing.size()},
                              {"duplicates", s.duplicates}, {"bad_index_lines", s.badLines}, {"compute_s", s.computeSeconds}})
                            .dump()
                            .c_str());
  } else {
    std::printf("batch-merge %s: %d requests: %d ok, %d failed, %zu missing (%d duplicate records) -> %s/index.jsonl, %s/summary.md\n",
                dir.c_str(), s.requests, s.ok, s.failed, s.missing.size(), s.duplicates, dir.c_str(), dir.c_str());
    for (const BatchRecord& r : s.failures) std::printf("  failed: line %d %s: %s\n", r.line, r.id.c_str(), r.error.c_str());
  }
  return s.failed > 0 || !s.missing.empty() ? 1 : 0;
}

int batchPlanCmd(const std::vector<std::string>& argv) {
  if (!argv.empty() && (argv[0] == "--help" || argv[0] == "-h")) {
    std::printf(
        "usage: longmotion batch-plan --out JOBS.jsonl [--scenes DIR] [--rooms N [--room-seed S]] [--walks K]\n"
        "         [--lengths 2,4,6] [--no-sits] [--seed S] [--outputs glb,json,npz,bvh]\n"
        "  Writes a job list for longmotion batch: per scene (every .glb of DIR, y up, and N generated rooms\n"
        "  S, S+1, ..) and motion length, K walks (default 2) between seeded walkable start and end points\n"
        "  whose route gives that length, and a 4-s and a 6-s sit on a seat when the scene has one. The same\n"
        "  options give the same list.\n");
    return 0;
  }
  Args a(argv, {"no-sits"}, {"out", "scenes", "rooms", "room-seed", "walks", "lengths", "seed", "outputs"}, "batch-plan");
  if (!a.has("out")) throw Error("batch-plan: --out JOBS.jsonl is required");
  if (!a.positional().empty()) throw Error("batch-plan: unexpected argument '" + a.positional()[0] + "'");
  BatchPlanOptions o;
  o.scenesDir = a.get("scenes");
  o.rooms = a.integer("rooms", 0, 0, 10000);
  o.roomSeed = std::uint64_t(a.number("room-seed", 1, 0, 1e9));
  o.walksPerLength = a.integer("walks", 2, 0, 1000);
  o.segments.clear();
  for (float s : a.has("lengths") ? a.floats("lengths", 3) : std::vector<float>{2, 4, 6}) {
    if (s != 2 && s != 4 && s != 6) throw Error("--lengths: " + std::to_string(int(s)) + " is not 2, 4 or 6 (seconds)");
    o.segments.push_back(int(s) / 2);
  }
  o.sits = !a.has("no-sits");
  o.seed = std::uint64_t(a.number("seed", 1, 0, 1e9));
  o.outputs = a.get("outputs");
  if (!o.outputs.empty()) parseBatchOutputs(o.outputs, "--outputs");
  int n = 0;
  const std::string text = planBatchJobs(o, &n);
  writeFileAtomic(a.get("out"), text);
  std::printf("batch-plan: %d requests -> %s\n", n, a.get("out").c_str());
  return 0;
}

}  // namespace lm::cli
