// Batch generation (batch.h): shard specs and the array-job environments, the shard rule, job
// lines, index records, and real small runs in a generated room: a bad line fails alone, a rerun
// skips what is complete, two shards merged equal one run byte for byte; the CLI's exit codes.
#define BOOST_TEST_MODULE batch
#include <boost/test/unit_test.hpp>

#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "cli_run.h"
#include "error_of.h"
#include "longmotion/batch.h"

namespace fs = std::filesystem;
using namespace lm;

namespace {

std::string tmpDir(const std::string& name) {
  const std::string d = std::string(LM_BINARY_DIR) + "/test_batch_" + name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}
std::string slurp(const std::string& p) { return clirun::slurp(p); }
void writeText(const std::string& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

using testing_errors::errorOf;

EnvLookup envOf(std::map<std::string, std::string> vars) {
  return [vars](const char* k) -> const char* {
    const auto it = vars.find(k);
    return it == vars.end() ? nullptr : it->second.c_str();
  };
}

// Three 2-s walks planned in generated room 3 plus a bad line (unknown key) in between: 4 lines.
std::string jobList(const std::string& dir) {
  BatchPlanOptions po;
  po.rooms = 1;
  po.roomSeed = 3;
  po.walksPerLength = 3;
  po.segments = {1};
  po.sits = false;
  int n = 0;
  std::string plan = planBatchJobs(po, &n);
  BOOST_REQUIRE_EQUAL(n, 3);
  const size_t second = plan.find('\n') + 1;
  plan.insert(second, R"({"id": "typo", "room": 3, "start": [1, 1], "end": [2, 2], "ned": 1})" "\n");
  const std::string path = dir + "/jobs.jsonl";
  writeText(path, plan);
  return path;
}

BatchRunOptions runOptions(const std::string& jobs, const std::string& out, BatchShard shard = {}) {
  BatchRunOptions o;
  o.jobsPath = jobs;
  o.outDir = out;
  o.modelsDir = std::string(LM_SOURCE_DIR) + "/models";
  o.shard = shard;
  o.threads = 2;
  return o;
}

// Output file name → bytes of every request output (not the index) in dir.
std::map<std::string, std::string> outputsOf(const std::string& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && e.path().extension() == ".json" && e.path().filename() != "summary.json")
      files[e.path().filename().string()] = slurp(e.path().string());
  return files;
}

}  // namespace

BOOST_AUTO_TEST_CASE(shard_specs) {
  BOOST_CHECK_EQUAL(parseBatchShard("0/4", "--shard").index, 0);
  BOOST_CHECK_EQUAL(parseBatchShard("3/4", "--shard").count, 4);
  BOOST_CHECK_EQUAL(errorOf([] { parseBatchShard("4/4", "--shard"); }),
                    "--shard: '4/4': the index must be below the count (shards are 0..N-1)");
  BOOST_CHECK_EQUAL(errorOf([] { parseBatchShard("1/0", "--shard"); }), "--shard: '1/0' has no shards (N must be at least 1)");
  BOOST_CHECK_EQUAL(errorOf([] { parseBatchShard("3", "--shard"); }), "--shard: '3' is not I/N (e.g. 0/4)");
  for (const char* bad : {"-1/4", "a/b", "1/", " 1/4", "1/4x", "1/99999999999"})
    BOOST_CHECK_MESSAGE(errorOf([bad] { parseBatchShard(bad, "--shard"); }).find("is not I/N with integers") != std::string::npos, bad);
  BOOST_CHECK_EQUAL(batchShardName(BatchShard{2, 4}), "2-of-4");
}

BOOST_AUTO_TEST_CASE(shard_from_the_environment) {
  auto slurm = batchShardFromEnvironment(envOf({{"SLURM_ARRAY_TASK_ID", "2"}, {"SLURM_ARRAY_TASK_COUNT", "4"}}), 0);
  BOOST_REQUIRE(slurm);
  BOOST_CHECK_EQUAL(slurm->index, 2);
  BOOST_CHECK_EQUAL(slurm->count, 4);
  // a resubmitted single task has an array of one: --shards gives N
  slurm = batchShardFromEnvironment(envOf({{"SLURM_ARRAY_TASK_ID", "2"}, {"SLURM_ARRAY_TASK_COUNT", "1"}}), 4);
  BOOST_CHECK_EQUAL(slurm->count, 4);
  const auto k8s = batchShardFromEnvironment(envOf({{"JOB_COMPLETION_INDEX", "5"}}), 8);
  BOOST_CHECK_EQUAL(k8s->index, 5);
  BOOST_CHECK_EQUAL(k8s->count, 8);
  BOOST_CHECK_EQUAL(batchShardFromEnvironment(envOf({{"AWS_BATCH_JOB_ARRAY_INDEX", "0"}}), 3)->count, 3);
  BOOST_CHECK(!batchShardFromEnvironment(envOf({}), 0));
  BOOST_CHECK_EQUAL(errorOf([] { batchShardFromEnvironment(envOf({{"AWS_BATCH_JOB_ARRAY_INDEX", "1"}}), 0); }),
                    "AWS_BATCH_JOB_ARRAY_INDEX is set but the shard count is not: give --shards N");
  BOOST_CHECK_EQUAL(errorOf([] { batchShardFromEnvironment(envOf({{"SLURM_ARRAY_TASK_ID", "x1"}, {"SLURM_ARRAY_TASK_COUNT", "4"}}), 0); }),
                    "SLURM_ARRAY_TASK_ID: 'x1' is not a non-negative integer");
  BOOST_CHECK_EQUAL(errorOf([] { batchShardFromEnvironment(envOf({{"SLURM_ARRAY_TASK_ID", "4"}, {"SLURM_ARRAY_TASK_COUNT", "4"}}), 0); }),
                    "SLURM_ARRAY_TASK_ID=4 is not below the shard count 4 (submit the array as 0..N-1, or give --shards N)");
  // the explicit spec wins over the environment; nothing at all is the whole list
  const auto env = envOf({{"SLURM_ARRAY_TASK_ID", "1"}, {"SLURM_ARRAY_TASK_COUNT", "2"}});
  BOOST_CHECK_EQUAL(resolveBatchShard("0/3", 0, env).count, 3);
  BOOST_CHECK_EQUAL(resolveBatchShard("", 0, env).index, 1);
  BOOST_CHECK_EQUAL(resolveBatchShard("", 0, envOf({})).count, 1);
  BOOST_CHECK(errorOf([] { resolveBatchShard("", 4, envOf({})); }).rfind("--shards 4 needs an array index", 0) == 0);
}

BOOST_AUTO_TEST_CASE(every_line_in_exactly_one_shard) {
  for (int n = 1; n <= 5; ++n)
    for (std::size_t line = 0; line < 23; ++line) {
      int owners = 0;
      for (int i = 0; i < n; ++i) owners += batchLineInShard(line, BatchShard{i, n});
      BOOST_CHECK_EQUAL(owners, 1);
      BOOST_CHECK(batchLineInShard(line, BatchShard{int(line % std::size_t(n)), n}));
    }
}

BOOST_AUTO_TEST_CASE(job_lines) {
  const BatchJob j = parseBatchLine(R"({"id": "a-1", "room": 7, "start": [1, 2], "end": [3, 4, 90], "outputs": ["bvh", "glb"]})", 3, "j:3", kBatchJson);
  BOOST_CHECK_EQUAL(j.id, "a-1");
  BOOST_CHECK_EQUAL(j.line, 3);
  BOOST_CHECK_EQUAL(j.outputs, unsigned(kBatchGlb | kBatchBvh));
  BOOST_CHECK_EQUAL(*j.request.room, 7u);
  BOOST_CHECK_EQUAL(*j.request.request.endHeadingDeg, 90.0f);
  BOOST_CHECK_EQUAL(parseBatchLine(R"({"id": "b", "scene": "s.glb", "start": [1, 2], "end": [3, 4]})", 1, "j:1", kBatchNpz).outputs,
                    unsigned(kBatchNpz));
  auto err = [](const std::string& text) { return errorOf([&] { parseBatchLine(text, 1, "j:1", kBatchJson); }); };
  BOOST_CHECK_EQUAL(err(R"({"room": 7, "start": [1, 2], "end": [3, 4]})"), "j:1: id: missing (every line needs a unique \"id\")");
  BOOST_CHECK_EQUAL(err(R"({"id": "../x", "room": 7, "start": [1, 2], "end": [3, 4]})"),
                    "j:1: id: must be 1-100 characters of A-Z a-z 0-9 . _ - and not start with '.'");
  BOOST_CHECK_EQUAL(err(R"({"id": "a", "room": 7, "start": [1, 2]})"), "j:1: start and end are required");
  BOOST_CHECK_EQUAL(err(R"({"id": "a", "start": [1, 2], "end": [3, 4]})"), "j:1: give one of scene or room");
  BOOST_CHECK_EQUAL(err(R"({"id": "a", "room": 7, "start": [1, 2], "end": [3, 4], "outputs": ["png"]})"),
                    "j:1: outputs: unknown output 'png' (glb, json, npz, bvh)");
  BOOST_CHECK(err(R"({"id": "a", "room": 7, "start": [NaN, 2], "end": [3, 4]})").rfind("j:1: invalid JSON: ", 0) == 0);
  BOOST_CHECK(err(R"({"id": "a", "room": 7, "start": [1, 2], "end": [3, 4], "speed": 2})").rfind("j:1: unknown key 'speed'", 0) == 0);
  BOOST_CHECK_EQUAL(err("[1]"), "j:1: a job line must be a JSON object, not array");
}

BOOST_AUTO_TEST_CASE(index_records_round_trip) {
  BatchRecord r;
  r.line = 7, r.id = "x", r.ok = true, r.scene = "room 3", r.action = "walk", r.sceneCached = true;
  r.metrics = {{"contact", 0.5}, {"frames", 62}};
  r.timings = {{"total", 0.25}};
  r.files = {{"json", 1234}};
  const BatchRecord back = decodeBatchRecord(encodeBatchRecord(r), "t");
  BOOST_CHECK_EQUAL(back.line, 7);
  BOOST_CHECK_EQUAL(back.id, "x");
  BOOST_CHECK(back.ok && back.sceneCached);
  BOOST_CHECK_EQUAL(back.metrics.at("frames"), 62);
  BOOST_CHECK_EQUAL(back.files.at("json"), 1234u);
  BOOST_CHECK_EQUAL(encodeBatchRecord(back), encodeBatchRecord(r));
  BOOST_CHECK(encodeBatchRecord(r).find('\n') == std::string::npos);
  BOOST_CHECK(errorOf([] { decodeBatchRecord(R"({"line": 1})", "t"); }).rfind("t: not an index record", 0) == 0);
}

BOOST_AUTO_TEST_CASE(runs_resume_and_merge) {
  const std::string dir = tmpDir("runs");
  const std::string jobs = jobList(dir), all = dir + "/all";
  // one run: the bad line fails alone
  BatchRunSummary s = runBatch(runOptions(jobs, all));
  BOOST_CHECK_EQUAL(s.total, 4);
  BOOST_CHECK_EQUAL(s.ok, 3);
  BOOST_CHECK_EQUAL(s.failed, 1);
  BOOST_CHECK_EQUAL(s.scenesPrepared, 1);  // one room, prepared once for three requests
  BOOST_CHECK_EQUAL(s.sceneCacheHits, 2);
  std::vector<BatchRecord> index = readBatchIndex(s.indexPath);
  BOOST_REQUIRE_EQUAL(index.size(), 4u);
  for (const BatchRecord& r : index) {
    BOOST_CHECK_EQUAL(r.ok, r.id != "typo");
    if (r.ok) BOOST_CHECK(batchOutputsComplete(r, all) && r.metrics.at("frames") > 30 && r.metrics.count("non_collision"));
    else BOOST_CHECK_EQUAL(r.error.rfind(jobs + ":2: unknown key 'ned'", 0), 0u);
  }
  const auto first = outputsOf(all);
  BOOST_CHECK_EQUAL(first.size(), 3u);
  // a rerun skips the complete requests (the failed line is tried again); the index keeps one line each
  s = runBatch(runOptions(jobs, all));
  BOOST_CHECK_EQUAL(s.skipped, 3);
  BOOST_CHECK_EQUAL(s.failed, 1);
  BOOST_CHECK_EQUAL(readBatchIndex(s.indexPath).size(), 4u);
  // a lost output and a torn index line (a killed task): only that request runs again, same bytes
  const std::string lost = first.begin()->first;
  fs::remove(all + "/" + lost);
  std::ofstream(s.indexPath, std::ios::app) << R"({"line": 3, "id": "to)";
  writeText(all + "/" + lost + ".tmp4242", "half");
  s = runBatch(runOptions(jobs, all));
  BOOST_CHECK_EQUAL(s.skipped, 2);
  BOOST_CHECK_EQUAL(s.ok, 3);
  BOOST_CHECK(outputsOf(all) == first);
  BOOST_CHECK(!fs::exists(all + "/" + lost + ".tmp4242"));
  // two shards in another folder, merged: every line once, outputs equal to the single run's
  const std::string sharded = dir + "/sharded";
  BatchMergeSummary m = [&] {
    runBatch(runOptions(jobs, sharded, BatchShard{1, 2}));
    return mergeBatch(sharded, jobs);
  }();
  BOOST_CHECK_EQUAL(m.requests, 2);
  BOOST_CHECK(m.missing == std::vector<int>({1, 3}));  // shard 0 has not run yet
  runBatch(runOptions(jobs, sharded, BatchShard{0, 2}));
  m = mergeBatch(sharded, jobs);
  BOOST_CHECK_EQUAL(m.requests, 4);
  BOOST_CHECK_EQUAL(m.ok, 3);
  BOOST_CHECK_EQUAL(m.failed, 1);
  BOOST_CHECK(m.missing.empty());
  BOOST_CHECK_EQUAL(m.duplicates, 0);
  BOOST_CHECK(m.metricMeans.at("contact") > 0.5);
  BOOST_CHECK_EQUAL(m.slowest.size(), 3u);
  BOOST_CHECK(outputsOf(sharded) == first);
  std::set<int> lines;
  for (const BatchRecord& r : readBatchIndex(sharded + "/index.jsonl")) BOOST_CHECK(lines.insert(r.line).second);
  BOOST_CHECK(lines == std::set<int>({1, 2, 3, 4}));
  BOOST_CHECK(slurp(sharded + "/summary.md").find("| 4 | 3 | 1 | 0 |") != std::string::npos);
}

BOOST_AUTO_TEST_CASE(plans_are_reproducible) {
  BatchPlanOptions po;
  po.rooms = 1;
  po.roomSeed = 7;
  po.walksPerLength = 2;
  po.segments = {1, 2};
  po.outputs = "glb,json";
  int n = 0;
  const std::string a = planBatchJobs(po, &n);
  BOOST_CHECK_EQUAL(a, planBatchJobs(po));
  BOOST_CHECK_EQUAL(n, 5);  // 2 lengths × 2 walks and the 4-s sit on a seat of the demo room
  BOOST_CHECK(a.find(R"("action":"sit")") != std::string::npos);
  std::istringstream in(a);
  std::string line;
  for (int k = 1; std::getline(in, line); ++k) BOOST_CHECK_EQUAL(parseBatchLine(line, k, "plan", kBatchJson).outputs, unsigned(kBatchGlb | kBatchJson));
  po.seed = 2;
  BOOST_CHECK_NE(a, planBatchJobs(po));
}

BOOST_AUTO_TEST_CASE(cli_exit_codes) {
  const std::string dir = tmpDir("cli");
  ::setenv("LONGMOTION_MODELS", (std::string(LM_SOURCE_DIR) + "/models").c_str(), 0);
  writeText(dir + "/bad.jsonl", "{\"id\": \"a\", \"room\": 3}\n");
  clirun::Result r = clirun::run("batch '" + dir + "/bad.jsonl' --out '" + dir + "/out'", "test_batch");
  BOOST_CHECK_EQUAL(r.code, 1);  // the batch completes; its one request failed
  BOOST_CHECK(r.out.find("1 requests: 0 ok (0 skipped), 1 failed") != std::string::npos);
  r = clirun::run("batch '" + dir + "/bad.jsonl' --out '" + dir + "/out' --shard 2/2", "test_batch");
  BOOST_CHECK_EQUAL(r.code, 2);
  BOOST_CHECK_EQUAL(r.err, "longmotion: error: --shard: '2/2': the index must be below the count (shards are 0..N-1)\n");
  r = clirun::run("batch-merge '" + dir + "/out' --jobs '" + dir + "/bad.jsonl'", "test_batch");
  BOOST_CHECK_EQUAL(r.code, 1);
  BOOST_CHECK(r.out.find("1 requests: 0 ok, 1 failed, 0 missing") != std::string::npos);
  for (const char* help : {"batch --help", "batch-merge --help", "batch-plan --help"}) {
    r = clirun::run(help, "test_batch");
    BOOST_CHECK_EQUAL(r.code, 0);
    BOOST_CHECK(r.out.rfind("usage: longmotion batch", 0) == 0);
  }
}
