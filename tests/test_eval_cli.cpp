// `longmotion eval` end to end on a tiny setup: a two-clip dataset built here (one training
// walk, one held-out jump of test subject 13), one generated room, --limit 1, 2-second runs of a
// few methods with and without the optimization, diversity over 2 seeds; every table, the CSVs,
// the HTML report (inline SVG bars, embedded PNG top views) and --json come out, within 30 s.
// Bad inputs give one clear error line. Weights: $LONGMOTION_MODELS (default <repo>/models).
#define BOOST_TEST_MODULE eval_cli
#include <boost/test/unit_test.hpp>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>

#include "cli_run.h"
#include "longmotion/dataset.h"

namespace fs = std::filesystem;

namespace {
std::string modelsDir() {
  const char* e = std::getenv("LONGMOTION_MODELS");
  return e && *e ? e : std::string(LM_SOURCE_DIR) + "/models";
}
std::string dataDir() {
  const char* e = std::getenv("LONGMOTION_DATA");
  return e ? e : std::string(LM_SOURCE_DIR) + "/../shared/data";
}
// Built once per test run (a few seconds).
const std::string& tinyDataset() {
  static const std::string path = [] {
    lm::DatasetOptions o;
    o.dataDir = dataDir();
    o.posePriorPath = modelsDir() + "/pose_prior.safetensors";
    o.pairings = 1;
    o.points = 512;
    o.mirror = false;
    o.segmentStride = 30;
    o.subgoalStride = 30;
    o.onlyFiles = {"02_01.bvh", "13_11.bvh"};
    const lm::DatasetResult r = lm::buildDataset(o);
    const std::string p = std::string(LM_BINARY_DIR) + "/eval_cli_tiny_dataset.safetensors";
    std::ofstream(p, std::ios::binary) << r.bytes;
    return p;
  }();
  return path;
}
clirun::Result runEval(const std::string& args, const std::string& tag) {
  return clirun::run(args, tag);
}
int lines(const std::string& s) { return int(std::count(s.begin(), s.end(), '\n')); }
}  // namespace

BOOST_AUTO_TEST_CASE(limit_1_end_to_end_within_30_s) {
  const std::string ds = tinyDataset();
  const std::string out = std::string(LM_BINARY_DIR) + "/eval_cli_out";
  fs::remove_all(out);
  const auto t0 = std::chrono::steady_clock::now();
  const auto r = runEval("eval --data '" + ds + "' --scenes none --rooms 1 --out '" + out + "' --models '" + modelsDir() +
                             "' --limit 1 --lengths 2 --methods linear,route_cvae,hsnms,ours --apd-cases 1 --apd-seeds 2 --json",
                         "eval_cli_e2e");
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  BOOST_TEST_MESSAGE("eval --limit 1: " << s << " s");
  BOOST_TEST_INFO(r.err);
  BOOST_REQUIRE(r.code == 0);
  if (!std::getenv("LM_SANITIZER")) BOOST_TEST(s < 30.0);  // the sanitizer build (build-asan) is 5-10x slower
  // progress lines and the elapsed time
  BOOST_TEST(r.err.find("table 1:") != std::string::npos);
  BOOST_TEST(r.err.find("[1/") != std::string::npos);
  BOOST_TEST(r.err.find("elapsed") != std::string::npos);
  const auto j = nlohmann::json::parse(r.out);
  BOOST_TEST(j["elapsed_s"].get<double>() > 0);
  BOOST_TEST(j["tables"].size() == 7u);
  BOOST_TEST(j["recon"].contains("HSNMS-like retrieval"));
  BOOST_TEST(j["recon"]["linear interpolation"]["segments"].get<int>() == 1);
  // one walk case of 2 s, 4 methods, w/o and w/ opt, all scored
  BOOST_TEST(j["cases"].size() == 1u);
  BOOST_TEST(j["runs"].size() == 8u);
  for (const auto& run : j["runs"]) {
    BOOST_TEST_INFO(run.dump());
    BOOST_TEST(run["ok"].get<bool>());
    BOOST_TEST(run["non_collision"].get<double>() > 0.5);
    BOOST_TEST(run["goal_m"].get<double>() < 0.5);
  }
  const std::string md = clirun::slurp(out + "/eval.md");
  for (const char* t : {"Table 1", "Table 2", "Table 3", "Table 4", "Diversity", "Acceptance check", "HSNMS-like retrieval w/ opt", "Route+CVAE"})
    BOOST_TEST(md.find(t) != std::string::npos, t);
  for (const char* f : {"table1.csv", "table2.csv", "table3.csv", "table4.csv", "diversity.csv", "summary.csv", "acceptance.csv", "runs.csv", "eval.json"})
    BOOST_TEST(fs::file_size(out + "/" + f) > 50u, f);
  BOOST_TEST(lines(clirun::slurp(out + "/runs.csv")) == 1 + 8);
  const std::string html = clirun::slurp(out + "/report.html");
  BOOST_TEST(html.find("<svg") != std::string::npos);
  BOOST_TEST(html.find("data:image/png;base64,iVBOR") != std::string::npos);  // PNG magic, embedded
  BOOST_TEST(html.find("src='http") == std::string::npos);                     // self-contained
}

BOOST_AUTO_TEST_CASE(bad_inputs_give_one_error_line) {
  const std::string out = std::string(LM_BINARY_DIR) + "/eval_cli_bad";
  struct Case {
    std::string args, expect;
  };
  const std::vector<Case> cases = {
      {"eval --data /nonexistent/ds.safetensors --out '" + out + "'", "--data /nonexistent/ds.safetensors: no such file"},
      {"eval --data '" + tinyDataset() + "' --scenes /nonexistent --out '" + out + "'", "--scenes /nonexistent: not a directory"},
      {"eval --data '" + tinyDataset() + "' --models /nonexistent --out '" + out + "'", "--models /nonexistent: not a directory"},
      {"eval --data '" + tinyDataset() + "' --models '" + std::string(LM_SOURCE_DIR) + "/docs' --out '" + out + "'",
       "pose_prior.safetensors is missing"},
      {"eval --data '" + tinyDataset() + "' --lengths 3 --out '" + out + "'", "--lengths: expected seconds among 2, 4, 6"},
      {"eval --data '" + tinyDataset() + "' --methods ours,magic --out '" + out + "'", "unknown method 'magic'"},
      {"eval --data '" + tinyDataset() + "' --limit -1 --out '" + out + "'", "--limit"},
      {"eval --data '" + tinyDataset() + "' --scenes none --rooms 0 --out '" + out + "'", "no scenes"},
      {"eval --frobnicate --out '" + out + "'", "frobnicate"},
      {"eval --data '" + std::string(LM_SOURCE_DIR) + "/models/pose_prior.safetensors' --out '" + out + "'", "not a longmotion dataset"},
  };
  int i = 0;
  for (const Case& c : cases) {
    const std::string args = c.args.find("--models") == std::string::npos ? c.args + " --models '" + modelsDir() + "'" : c.args;
    const auto r = runEval(args, "eval_cli_bad" + std::to_string(i++));
    BOOST_TEST_INFO(args + "\n" + r.err);
    BOOST_TEST(r.code == 2);
    BOOST_TEST(lines(r.err) == 1);
    BOOST_TEST(r.err.rfind("longmotion: error: ", 0) == 0);
    BOOST_TEST(r.err.find(c.expect) != std::string::npos);
  }
}

// eval realism: the captured rows (every test-split category, the train walks) and 3 methods'
// single 2-second walk w/o opt, w/ opt without and with the foot lock, in the markdown, CSV and
// JSON outputs.
BOOST_AUTO_TEST_CASE(realism_limit_1_end_to_end) {
  const std::string out = std::string(LM_BINARY_DIR) + "/eval_cli_realism";
  fs::remove_all(out);
  const auto t0 = std::chrono::steady_clock::now();
  const auto r = runEval("eval realism --data '" + tinyDataset() + "' --mocap '" + dataDir() + "' --rooms 1 --out '" + out + "' --models '" +
                             modelsDir() + "' --limit 1 --lengths 2 --methods linear,hsnms,ours --no-film --fid-stride 20 --fid-clips 16 --json",
                         "eval_cli_realism");
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  BOOST_TEST_MESSAGE("eval realism --limit 1: " << s << " s");
  BOOST_TEST_INFO(r.err);
  BOOST_REQUIRE(r.code == 0);
  BOOST_TEST(r.err.find("mocap test daz_friendly/07_01.bvh") != std::string::npos);  // one progress line per clip and run
  BOOST_TEST(r.err.find("[9/9]") != std::string::npos);  // 3 methods × (w/o opt, w/ opt no foot lock, w/ opt)
  const auto j = nlohmann::json::parse(r.out);
  BOOST_TEST(j["reference"].get<std::string>() == "mocap_test_walk");
  std::map<std::string, nlohmann::json> rows;
  for (const auto& row : j["rows"]) rows[row["key"].get<std::string>()] = row;
  for (const char* k : {"mocap_test_walk", "mocap_test_jump", "mocap_test_sit", "mocap_train_walk", "linear_noopt_walk", "hsnms_opt_walk", "ours_opt_nolock_walk",
                        "ours_noopt_walk", "ours_opt_walk"})
    BOOST_TEST(rows.count(k) == 1u, k);
  const auto& ref = rows["mocap_test_walk"];
  BOOST_TEST(ref["motions"].get<int>() >= 12);  // every test walk gives a 2 s piece
  BOOST_TEST(ref["metrics"]["cadence_spm"].get<double>() > 90.0);
  BOOST_TEST(ref["metrics"]["cadence_spm"].get<double>() < 130.0);
  BOOST_TEST(ref["vs_reference"]["foot_skate_toe_ratio"].get<double>() == 1.0);
  const auto& ours = rows["ours_opt_walk"];
  BOOST_TEST(ours["motions"].get<int>() == 1);
  BOOST_TEST(ours["failed"].get<int>() == 0);
  for (const char* k : {"foot_skate_toe_mps", "contact_fraction", "swing_clearance_m", "step_length_m", "cadence_spm", "speed_mps",
                        "knee_flexion_range_deg", "pelvis_height_range_m", "jerk_mps3"})
    BOOST_TEST(ours["metrics"].contains(k), k);
  BOOST_TEST(ours["metrics"]["speed_mps"].get<double>() > 0.2);
  // the learned realism distance (references from the first 16 clips of each split, windows every
  // 20 frames: the plumbing, not the figures): a floor per kind, a distance and its ratio on the
  // captured rows; one 2-s run is a single window, so no distance (null)
  const double floorWalk = j["info"]["realism_fid_floor"]["walk"].get<double>();
  BOOST_TEST(floorWalk > 0.0);
  BOOST_TEST(ref["extra"]["realism_fid"].get<double>() >= 0.0);
  BOOST_TEST(rows["mocap_train_walk"]["extra"]["fid_x_floor"].get<double>() > 0.0);
  BOOST_TEST(ours["extra"].contains("realism_fid"));
  BOOST_TEST(ours["extra"]["realism_fid"].is_null());
  const std::string md = clirun::slurp(out + "/realism.md");
  BOOST_TEST(md.find("| motion capture, walks (test) |") != std::string::npos);
  BOOST_TEST(md.find("skate × mocap") != std::string::npos);
  BOOST_TEST(md.find("Ours w/ opt, walk cases") != std::string::npos);
  BOOST_TEST(lines(clirun::slurp(out + "/realism.csv")) == 1 + int(j["rows"].size()));
  BOOST_TEST(fs::file_size(out + "/realism.json") > 100u);

  // bad input: one error line
  for (const auto& [args, expect] : std::vector<std::pair<std::string, std::string>>{
           {"eval realism --lengths 3", "--lengths: expected seconds among 2, 4, 6"},
           {"eval realism --methods ours,magic", "unknown method 'magic'"},
           {"eval realism --data /nonexistent/ds.safetensors", "--data /nonexistent/ds.safetensors: no such file"},
           {"eval realism --no-synthesis --mocap /nonexistent", "/nonexistent/mocap/cmu/manifest.tsv: cannot open"}}) {
    const auto b = runEval(args + " --out '" + out + "_bad'", "eval_cli_realism_bad");
    BOOST_TEST_INFO(args + "\n" + b.err);
    BOOST_TEST(b.code == 2);
    BOOST_TEST(lines(b.err) == 1);
    BOOST_TEST(b.err.find(expect) != std::string::npos);
  }
}

BOOST_AUTO_TEST_CASE(subjects_and_help) {
  const auto h = runEval("eval all --help", "eval_cli_help");
  BOOST_TEST(h.code == 0);
  BOOST_TEST(h.out.find("--limit N") != std::string::npos);
  const auto l = runEval("eval --help", "eval_cli_list");
  BOOST_TEST(l.code == 0);
  BOOST_TEST(l.out.find("recon") != std::string::npos);
  BOOST_TEST(l.out.find("all") != std::string::npos);
  BOOST_TEST(l.out.find("realism") != std::string::npos);
  const auto rh = runEval("eval realism --help", "eval_cli_realism_help");
  BOOST_TEST(rh.code == 0);
  BOOST_TEST(rh.out.find("--no-synthesis") != std::string::npos);
}
