// End-to-end check of `longmotion bench nn`: --json prints one object with the documented keys
// (positive, finite numbers; no timing thresholds), --help exits 0, bad options give one error line.
#define BOOST_TEST_MODULE cli_bench_nn
#include <boost/test/unit_test.hpp>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli_run.h"

namespace {
using clirun::Result;
Result run(const std::string& args) { return clirun::run(args, "cli_bench_nn"); }
}  // namespace

BOOST_AUTO_TEST_CASE(json_contract) {
  Result r = run("bench nn --json --reps 1");
  BOOST_REQUIRE_MESSAGE(r.code == 0, r.err);
  BOOST_TEST(std::count(r.out.begin(), r.out.end(), '\n') == 1);
  nlohmann::json j = nlohmann::json::parse(r.out);
  for (const char* k : {"mlp_gflops", "pointnet_gflops", "matmul_gflops", "mlp_vs_matmul", "mlp_ms", "pointnet_ms"}) {
    BOOST_REQUIRE_MESSAGE(j.contains(k) && j[k].is_number(), k);
    double v = j[k].get<double>();
    BOOST_TEST((std::isfinite(v) && v > 0), k << " = " << v);
  }
}

BOOST_AUTO_TEST_CASE(help_and_errors) {
  Result h = run("bench nn --help");
  BOOST_TEST(h.code == 0);
  BOOST_TEST(h.out.find("mlp_gflops") != std::string::npos);
  Result b = run("bench nn --bogus");
  BOOST_TEST(b.code == 2);
  BOOST_TEST(b.err == "longmotion: error: bench nn: unknown option --bogus (see --help)\n");
  Result n = run("bench nn --reps 0");
  BOOST_TEST(n.code == 2);
  BOOST_TEST(b.out.empty());
  BOOST_TEST(n.err.find("--reps") != std::string::npos);
}

// `longmotion bench` (the synthesis bench): a 2-second request, native only, one repetition. The
// JSON has the headline keys, every stage's time and FLOP figures, and the stage times fit
// inside the total (no thresholds on speed: that is what the bench itself reports).
BOOST_AUTO_TEST_CASE(synthesis_bench_json_contract) {
  const char* e = std::getenv("LONGMOTION_MODELS");
  const std::string models = e && *e ? e : std::string(LM_SOURCE_DIR) + "/models";
  if (!std::ifstream(models + "/cvae_ours.safetensors").good()) {
    BOOST_TEST_MESSAGE("weights missing in " << models << ": skipped");
    return;
  }
  Result r = run("bench --json --no-wasm --repeat 1 --lengths 2 --models '" + models + "' --data /nonexistent");
  BOOST_REQUIRE_MESSAGE(r.code == 0, r.err);
  nlohmann::json j = nlohmann::json::parse(r.out);
  for (const char* k : {"synth_6s_native_s", "synth_6s_wasm_s", "scene_prep_drake_s", "scaling_60s_over_6s"})
    BOOST_TEST(j[k].is_null(), k);  // no 6 s or 60 s request, --no-wasm, no data folder: present, null
  BOOST_TEST(j["eigen_matmul_gflops"].get<double>() > 0);
  BOOST_REQUIRE(j["native"].size() == 1);
  const auto& n = j["native"][0];
  BOOST_TEST(n["request"] == "2s");
  BOOST_TEST(n["segments"] == 1);
  BOOST_TEST(n["frames"] == 62);  // one 2-second segment at 30 fps, both ends included
  const double total = n["synthesize_s"];
  BOOST_TEST(total > 0);
  BOOST_TEST(n["cvae_s"].get<double>() + n["route_pose_s"].get<double>() + n["optimize_s"].get<double>() <= total + 1e-3);
  double stages = 0;
  for (const auto& s : n["optimize_stages"]) stages += s["total_s"].get<double>();
  BOOST_TEST(n["optimize_stages"].size() == 2);
  BOOST_TEST(stages <= n["optimize_s"].get<double>() + 1e-3);
  for (const char* k : {"optimize_decoder_gflops", "optimize_body_gflops", "cvae_gflop", "route_pose_gflop", "export_glb_bytes"})
    BOOST_TEST(n[k].get<double>() > 0, k);
  BOOST_TEST(j["scene_prep"]["room7_1t"]["sdf_s"].get<double>() > 0);
  Result bad = run("bench --lengths 3");
  BOOST_TEST(bad.code == 2);
  BOOST_TEST(bad.err == "longmotion: error: --lengths: each length must be an even number of seconds in 2..120\n");
}
