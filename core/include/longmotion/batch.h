// longmotion — batch generation: `longmotion batch`, `batch-merge` and `batch-plan` (docs/batch.md).
//
// A job list (JOBS.jsonl) holds one synthesis request per line: the request JSON of
// request_json.h plus "id" and optionally "outputs". Shard I of N takes the lines whose 0-based
// line number is ≡ I (mod N), so array-job engines (Slurm, Kubernetes Indexed Jobs, AWS Batch)
// split a list without coordination. Each shard writes DIR/<id>.<ext> (temporary file + rename)
// and one line per request to DIR/index/<I>-of-<N>.jsonl; a rerun skips requests whose outputs are
// complete, so a killed task is resumed by running it again. batch-merge joins the shard indexes.
#pragma once
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "longmotion/networks.h"
#include "longmotion/request_json.h"

namespace lm {

// ------------------------------------------------------------------ shards

struct BatchShard {
  int index = 0, count = 1;  ///< 0 ≤ index < count
};
/// Largest shard count accepted.
constexpr int kMaxBatchShards = 1000000;

/// Parses "I/N" (decimal integers, 0 ≤ I < N ≤ kMaxBatchShards). Throws lm::Error
/// "<what>: '<spec>' <reason>".
BatchShard parseBatchShard(const std::string& spec, const std::string& what);

/// Looks an environment variable up (nullptr when unset); tests pass their own.
using EnvLookup = std::function<const char*(const char*)>;
/// The shard an array-job engine gives through the environment, first match:
///   SLURM_ARRAY_TASK_ID (N = `count` when > 0, else SLURM_ARRAY_TASK_COUNT; the array must be
///     0-based, --array=0-(N-1));
///   JOB_COMPLETION_INDEX (Kubernetes Indexed Job) and AWS_BATCH_JOB_ARRAY_INDEX (N = `count`).
/// nullopt when none is set. Throws lm::Error naming the variable when its value is not a
/// non-negative integer, when N is unknown (no `count` for Kubernetes / AWS) or index ≥ N.
std::optional<BatchShard> batchShardFromEnvironment(const EnvLookup& env, int count);

/// The shard of a run: `spec` ("I/N") when not empty, else the environment's
/// (batchShardFromEnvironment with `count`), else 0/1 (the whole list). Throws lm::Error for a bad
/// spec ("--shard: ..."), a bad environment, and a count > 0 with neither spec nor environment
/// ("--shards N needs an array index ...").
BatchShard resolveBatchShard(const std::string& spec, int count, const EnvLookup& env);

/// The shard rule: line `lineIndex` (0-based) belongs to shard lineIndex mod count.
bool batchLineInShard(std::size_t lineIndex, const BatchShard& shard);
/// "I-of-N": the shard's index file name without .jsonl.
std::string batchShardName(const BatchShard& shard);

// ------------------------------------------------------------------ job lines

/// Output kinds of a request (bit flags): DIR/<id>.glb (scene + animated body + sub-goal bodies),
/// .json (motion JSON, docs/motion-json.md), .npz (AMASS), .bvh.
enum BatchOutput : unsigned { kBatchGlb = 1, kBatchJson = 2, kBatchNpz = 4, kBatchBvh = 8 };
/// "glb,json,npz,bvh" (any non-empty subset) → flags; throws lm::Error "<what>: ..." otherwise.
unsigned parseBatchOutputs(const std::string& list, const std::string& what);
/// The extensions of `outputs`, in the order glb, json, npz, bvh.
std::vector<std::string> batchOutputExtensions(unsigned outputs);

struct BatchJob {
  int line = 0;          ///< 1-based line number in the job list
  std::string id;        ///< file stem of the outputs
  RequestFile request;   ///< exactly one of scene / room; start and end set
  unsigned outputs = kBatchJson;
};

/// A job list line: (1-based line number, text).
struct BatchLine {
  int line = 0;
  std::string text;
};
/// Reads the job list; blank lines (only spaces) are left out but keep their line numbers. Throws
/// lm::Error "<path>: ..." when the file cannot be read or a line is longer than kMaxRequestBytes.
std::vector<BatchLine> readBatchLines(const std::string& path);

/// True for 1–100 characters of [A-Za-z0-9._-] not starting with '.' (a file stem in DIR).
bool batchIdValid(const std::string& id);
/// Parses one line: a JSON object with "id" (1–100 characters of [A-Za-z0-9._-], not starting
/// with '.'), optional "outputs" (array of "glb", "json", "npz", "bvh"; default `defaultOutputs`)
/// and the keys of request_json.h, which must give a scene or room, start and end. Throws
/// lm::Error "<what>: ..." (one line, the request parser's messages for request keys).
BatchJob parseBatchLine(const std::string& text, int line, const std::string& what, unsigned defaultOutputs);

// ------------------------------------------------------------------ index records

/// One request's line in a shard index.
struct BatchRecord {
  int line = 0;
  std::string id;                            ///< empty when the line had no valid id
  bool ok = false;
  std::string error;                         ///< the one-line message of a failed request
  std::string scene;                         ///< scene file or "room N"
  std::string action;                        ///< "walk", "sit", "lie"
  bool sceneCached = false;                  ///< the prepared scene came from the cache
  std::map<std::string, double> metrics;     ///< frames, seconds, non_collision, contact, …
  std::map<std::string, double> timings;     ///< scene_prep, synthesize, write, total (seconds)
  std::map<std::string, std::uint64_t> files;  ///< extension → bytes written
};
/// One JSON object on one line (no newline): line, id, status "ok" | "failed", error, scene,
/// action, scene_cached, metrics, timings_s, files.
std::string encodeBatchRecord(const BatchRecord& r);
/// Inverse of encodeBatchRecord. Throws lm::Error "<what>: ..." for anything else.
BatchRecord decodeBatchRecord(const std::string& text, const std::string& what);
/// The records of an index file, in order; a line that does not decode (the torn last line of a
/// killed task) is left out and counted in *bad. A missing file gives no records.
std::vector<BatchRecord> readBatchIndex(const std::string& path, int* bad = nullptr);
/// DIR/<id>.<ext>.
std::string batchOutputPath(const std::string& dir, const std::string& id, const std::string& ext);
/// True when r is ok and every file it lists exists in dir with the recorded size.
bool batchOutputsComplete(const BatchRecord& r, const std::string& dir);

// ------------------------------------------------------------------ running a shard

struct BatchRunOptions {
  std::string jobsPath, outDir, modelsDir;
  NetVariant variant = NetVariant::Ours;
  BatchShard shard;
  int threads = 1;               ///< requests synthesized at once
  unsigned defaultOutputs = kBatchJson;
  int sceneCache = 4;            ///< prepared scenes kept in memory (least recently used out); 0 = none
};

struct BatchProgress {
  int done = 0, total = 0, failed = 0, skipped = 0;  ///< done counts failed and skipped requests
  double elapsedSeconds = 0;
  std::string last;                                  ///< the id (or line) just finished
};
/// "12/40 done (1 failed, 3 skipped)  2.10 req/s  ETA 0:14": the rate over the requests run in
/// this process (skipped ones excluded), ETA from it.
std::string formatBatchProgress(const BatchProgress& p);

struct BatchRunSummary {
  int total = 0, ok = 0, failed = 0, skipped = 0;  ///< requests of the shard
  int scenesPrepared = 0, sceneCacheHits = 0;
  double wallSeconds = 0, scenePrepSeconds = 0;
  std::string indexPath;
};
/// Runs the shard's requests of the job list: loads the weights and the body once, prepares each
/// scene once while it stays in the cache, synthesizes with `threads` workers and writes the
/// outputs and the shard index (rewritten first with the records of the requests already done:
/// same id, the outputs the line asks for, each with its recorded size; those are skipped, and
/// temporary files a killed run left for the shard's ids are removed). A bad line, a
/// missing scene or a failed synthesis is recorded as failed with its message and the shard goes
/// on; the motion JSON's metrics leave the timings out, so outputs do not depend on the machine.
/// progress is called after each request (from one thread at a time). Throws lm::Error only for
/// what stops the whole shard: an unreadable job list, missing weights, an unwritable DIR.
BatchRunSummary runBatch(const BatchRunOptions& options, const std::function<void(const BatchProgress&)>& progress = {});

// ------------------------------------------------------------------ merging

struct BatchMergeSummary {
  int requests = 0, ok = 0, failed = 0, duplicates = 0, badLines = 0;
  std::vector<int> missing;                  ///< job-list lines without a record (with a job list)
  std::vector<BatchRecord> failures, slowest;  ///< failures in line order; the 5 slowest ok requests
  std::map<std::string, double> metricMeans; ///< mean of each metric over the ok requests
  double computeSeconds = 0;                 ///< sum of the requests' total times
};
/// Merges DIR/index/*.jsonl into DIR/index.jsonl (one record per job-list line, in line order; of
/// several records of a line an ok one with complete outputs wins, else the last) and writes
/// DIR/summary.json and DIR/summary.md. With jobsPath, lines of the list that have no record are
/// reported as missing. Throws lm::Error "<DIR>: ..." when DIR/index holds no index file.
BatchMergeSummary mergeBatch(const std::string& dir, const std::string& jobsPath = "");

// ------------------------------------------------------------------ planning

struct BatchPlanOptions {
  std::string scenesDir;          ///< every .glb in it (sorted); empty = none
  int rooms = 0;                  ///< generated rooms roomSeed, roomSeed + 1, …
  std::uint64_t roomSeed = 1;
  int walksPerLength = 2;         ///< walks per scene and motion length
  std::vector<int> segments = {1, 2, 3};  ///< motion lengths in 2-s segments
  bool sits = true;               ///< a sit of 4 s and one of 6 s per scene with a usable seat
  std::uint64_t seed = 1;         ///< sampler seed: same options → same list
  std::string outputs;            ///< "outputs" of every line ("glb,json"); empty = the batch default
};
/// The job list (JSONL text, one request per line, ids "<scene>-<kind>-<n>") of seeded start / end
/// points sampled on each scene's walkable map as the evaluation's cases are (eval_cases.h),
/// walks whose planned route gives the requested lengths and sits that end on a seat. Throws
/// lm::Error for no scenes, an unusable scenes folder or nothing planned.
std::string planBatchJobs(const BatchPlanOptions& options, int* count = nullptr);

}  // namespace lm
