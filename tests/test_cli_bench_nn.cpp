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
