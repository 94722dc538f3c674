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

}  // namespace lm::cli
