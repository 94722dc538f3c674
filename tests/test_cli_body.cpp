// End-to-end checks of the CLI's body commands: JSON contract, GLB output, and one clear error
// line with a non-zero exit for every kind of bad input.
#define BOOST_TEST_MODULE cli_body
#include <boost/test/unit_test.hpp>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli_run.h"
#include "npz_writer.h"

namespace {

using clirun::Result;
using clirun::slurp;
Result run(const std::string& args) { return clirun::run(args, "cli_body"); }

std::string tmp(const std::string& name) { return std::string(LM_BINARY_DIR) + "/cli_body_" + name; }

void expectCleanError(const std::string& args, const std::string& mention) {
  Result r = run(args);
  BOOST_TEST(r.code == 2, args << " exited " << r.code);
  BOOST_TEST(r.out.empty(), args << " printed to stdout: " << r.out);
  // exactly one line, starting with the program's prefix, naming the input
  BOOST_TEST(std::count(r.err.begin(), r.err.end(), '\n') == 1, args << " stderr: " << r.err);
  BOOST_TEST(r.err.rfind("longmotion: error: ", 0) == 0, r.err);
  BOOST_TEST(r.err.find(mention) != std::string::npos, "'" << mention << "' not in: " << r.err);
}

}  // namespace

BOOST_AUTO_TEST_CASE(inspect_body_json_contract) {
  Result r = run("inspect body --json");
  BOOST_REQUIRE(r.code == 0);
  auto j = nlohmann::json::parse(r.out);
  BOOST_TEST(j["joints"].get<int>() == 55);
  BOOST_TEST(j["closed"].get<bool>());
  BOOST_TEST(j["max_influences"].get<int>() <= 4);
  BOOST_TEST(j["rest_joint_max_err_m"].get<double>() <= 0.01);
  BOOST_TEST(j["stature_m"].get<double>() >= 1.60);
  BOOST_TEST(j["stature_m"].get<double>() <= 1.80);
  BOOST_TEST(j["vertices"].get<int>() >= 3000);
  BOOST_TEST(j["vertices"].get<int>() <= 12000);
  for (const char* part : {"left_foot_sole", "right_foot_sole", "gluteus", "back", "thighs", "left_hand", "right_hand"})
    BOOST_TEST(j["contact_parts"][part].get<int>() > 0, part);
  // β shapes the body: the stature component makes it taller
  Result tall = run("inspect body --json --beta 2");
  BOOST_REQUIRE(tall.code == 0);
  BOOST_TEST(nlohmann::json::parse(tall.out)["stature_m"].get<double>() > j["stature_m"].get<double>() + 0.1);
}

BOOST_AUTO_TEST_CASE(inspect_body_writes_a_valid_glb) {
  const std::string out = tmp("body.glb");
  std::filesystem::remove(out);
  Result r = run("inspect body --out '" + out + "'");
  BOOST_REQUIRE(r.code == 0);
  const std::string bytes = slurp(out);
  BOOST_REQUIRE(bytes.size() > 1000);
  BOOST_TEST(bytes.substr(0, 4) == "glTF");
  BOOST_TEST(!std::filesystem::exists(out + ".tmp"));
  const std::string log = tmp("validator.txt");
  const std::string cmd = "node '" + std::string(LM_SOURCE_DIR) + "/tests/js/validate_glb.mjs' '" + out + "' > '" + log + "' 2>&1";
  BOOST_TEST(std::system(cmd.c_str()) == 0, slurp(log));
}

BOOST_AUTO_TEST_CASE(inspect_poses_writes_the_default_body) {
  const std::string out = tmp("demo.glb");
  std::filesystem::remove(out);
  Result r = run("inspect poses --out '" + out + "'");
  BOOST_REQUIRE(r.code == 0);
  BOOST_TEST(r.out.find("inspect poses:") != std::string::npos);
  BOOST_TEST(slurp(out).substr(0, 4) == "glTF");
}

BOOST_AUTO_TEST_CASE(help_everywhere) {
  for (const char* a : {"--help", "inspect --help", "inspect body --help", "bench --help", "bench body --help", "demo --help", "synthesize --help", "inspect poses --help"}) {
    Result r = run(a);
    BOOST_TEST(r.code == 0, a);
    BOOST_TEST(r.out.find("usage") != std::string::npos, a);
  }
}

BOOST_AUTO_TEST_CASE(bad_inputs_give_one_clear_line) {
  expectCleanError("inspect body --beta 1,2,3,4,5,6,7,8,9,10,11", "--beta");
  expectCleanError("inspect body --beta 1,nan", "--beta");
  expectCleanError("inspect body --beta 9", "--beta");
  expectCleanError("inspect body --beta 1,,2", "--beta");
  expectCleanError("inspect body --frobnicate", "--frobnicate");
  expectCleanError("inspect body --smplx /nonexistent/SMPLX.npz", "/nonexistent/SMPLX.npz");
  expectCleanError("inspect wardrobe", "wardrobe");
  expectCleanError("fly", "fly");
  expectCleanError("bench body --frames 0", "--frames");
  // --smplx on a file that is not a zip
  const std::string notZip = tmp("not_a_zip.npz");
  npzw::writeFile(notZip, npzw::Bytes{'h', 'e', 'l', 'l', 'o', ' ', 'w', 'o', 'r', 'l', 'd', ' ', 'n', 'o', 't', ' ', 'z', 'i', 'p', ' ', '!', '!'});
  expectCleanError("inspect body --smplx '" + notZip + "'", "not_a_zip.npz");
  // a zip in npz layout whose arrays have the wrong shapes
  std::vector<float> vt(30, 0.0f);  // v_template 10×3 but faces point past it and no other members
  std::vector<int32_t> f = {0, 1, 99};
  const npzw::Bytes z = npzw::zip({{"v_template.npy", npzw::npyOf("<f4", {10, 3}, vt)},
                                   {"f.npy", npzw::npyOf("<i4", {1, 3}, f)}});
  const std::string badShapes = tmp("bad_shapes.npz");
  npzw::writeFile(badShapes, z);
  expectCleanError("inspect body --smplx '" + badShapes + "'", "bad_shapes.npz");
  // a failed run leaves no output file behind
  const std::string out = tmp("never.glb");
  std::filesystem::remove(out);
  expectCleanError("inspect body --smplx '" + badShapes + "' --out '" + out + "'", "bad_shapes.npz");
  BOOST_TEST(!std::filesystem::exists(out));
  BOOST_TEST(!std::filesystem::exists(out + ".tmp"));
}

BOOST_AUTO_TEST_CASE(bench_body_reports_sparse_and_dense) {
  Result r = run("bench body --frames 5 --json");
  BOOST_REQUIRE(r.code == 0);
  auto j = nlohmann::json::parse(r.out);
  for (const char* k : {"sparse_forward_ms_per_frame", "sparse_forward_backward_ms_per_frame", "dense_forward_ms_per_frame",
                        "dense_forward_backward_ms_per_frame"})
    BOOST_TEST(j[k].get<double>() > 0.0, k);
  BOOST_TEST(j["frames"].get<int>() == 5);
}
