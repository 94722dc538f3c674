// `longmotion inspect scene` / `bench scene` end to end: the three rooms, generated rooms with and
// without the furniture library, PNGs that show what the JSON says, bad inputs → exit 2 + one line.
#define BOOST_TEST_MODULE scene_cli
#include <boost/test/unit_test.hpp>

#include <sys/wait.h>
#include <zlib.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

using nlohmann::json;

namespace {
std::string dataDir() {
  const char* e = std::getenv("LONGMOTION_DATA");
  return e && *e ? std::string(e) : std::string(LM_SOURCE_DIR) + "/../shared/data";
}
std::string cli() {
  const char* e = std::getenv("LONGMOTION_CLI");
  return e && *e ? std::string(e) : std::string(LM_BINARY_DIR) + "/longmotion";
}
std::string tmp(const std::string& name) { return std::string(LM_BINARY_DIR) + "/test_scene_cli_" + name; }
std::string readAll(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}
struct Run { int code; std::string out, err; };
Run run(const std::string& args) {
  const std::string o = tmp("stdout.txt"), e = tmp("stderr.txt");
  const int st = std::system((cli() + " " + args + " > " + o + " 2> " + e).c_str());
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, readAll(o), readAll(e)};
}
struct Png { int w = 0, h = 0; std::vector<unsigned char> rgb; };
uint32_t be32(const std::string& s, size_t p) {
  return uint32_t((unsigned char)s[p]) << 24 | uint32_t((unsigned char)s[p + 1]) << 16 | uint32_t((unsigned char)s[p + 2]) << 8 |
         uint32_t((unsigned char)s[p + 3]);
}
Png readPng(const std::string& path) {
  const std::string s = readAll(path);
  Png p;
  BOOST_REQUIRE(s.size() > 33);
  BOOST_REQUIRE(s.compare(0, 8, std::string("\x89PNG\r\n\x1a\n", 8)) == 0);
  std::string idat;
  size_t pos = 8;
  while (pos + 12 <= s.size()) {
    const uint32_t len = be32(s, pos);
    const std::string type = s.substr(pos + 4, 4);
    const std::string data = s.substr(pos + 8, len);
    const uint32_t crc = be32(s, pos + 8 + len);
    BOOST_REQUIRE(crc == uint32_t(crc32(0, reinterpret_cast<const Bytef*>(s.data() + pos + 4), uInt(len + 4))));
    if (type == "IHDR") { p.w = int(be32(data, 0)); p.h = int(be32(data, 4)); }
    if (type == "IDAT") idat += data;
    pos += 12 + len;
  }
  std::vector<unsigned char> raw(size_t(p.h) * (size_t(p.w) * 3 + 1));
  uLongf n = uLongf(raw.size());
  BOOST_REQUIRE(uncompress(raw.data(), &n, reinterpret_cast<const Bytef*>(idat.data()), uLong(idat.size())) == Z_OK);
  BOOST_REQUIRE(n == raw.size());
  for (int y = 0; y < p.h; ++y) {
    BOOST_REQUIRE(raw[size_t(y) * (size_t(p.w) * 3 + 1)] == 0);
    p.rgb.insert(p.rgb.end(), raw.begin() + long(y) * (p.w * 3 + 1) + 1, raw.begin() + long(y + 1) * (p.w * 3 + 1));
  }
  return p;
}
long count(const Png& p, int r, int g, int b) {
  long c = 0;
  for (size_t i = 0; i < p.rgb.size(); i += 3) c += p.rgb[i] == r && p.rgb[i + 1] == g && p.rgb[i + 2] == b;
  return c;
}

/// Runs inspect with --json --png and checks the JSON fields and that the PNG agrees.
json inspect(const std::string& what, const std::string& tag) {
  const std::string png = tmp(tag + ".png"), glb = tmp(tag + ".glb");
  Run r = run("inspect scene " + what + " --json --png " + png + " --out " + glb);
  BOOST_REQUIRE_MESSAGE(r.code == 0, r.err);
  json j = json::parse(r.out);
  for (const char* k : {"triangles", "objects", "bounds_min", "bounds_max", "sdf", "walkable_m2", "seats", "beds"})
    BOOST_TEST(j.contains(k), "missing " << k);
  BOOST_TEST(j["triangles"].get<int>() > 0);
  BOOST_TEST(j["objects"].size() > 0u);
  BOOST_TEST(j["sdf"]["voxel_m"].get<double>() == 0.02, boost::test_tools::tolerance(1e-6));
  BOOST_TEST(j["sdf"]["dims"].size() == 3u);
  BOOST_TEST(j["sdf"]["build_s"].get<double>() > 0);
  // PNG at 50 px/m: green (largest walkable component) pixels ≈ its area; red seat outlines iff
  // seats; blue bed outlines iff beds.
  Png p = readPng(png);
  const double px = 1.0 / (50.0 * 50.0);
  const double green = double(count(p, 185, 228, 185)) * px;
  const double largest = j["walkable_largest_m2"].get<double>();
  BOOST_TEST_MESSAGE(tag << ": walkable " << j["walkable_m2"] << " m², largest " << largest << ", PNG green " << green
                         << " m², seats " << j["seats"].size() << ", beds " << j["beds"].size());
  BOOST_TEST(std::fabs(green - largest) <= 0.12 * largest + 0.05);
  BOOST_TEST((count(p, 215, 25, 25) > 0) == (j["seats"].size() > 0));
  BOOST_TEST((count(p, 20, 40, 190) > 0) == (j["beds"].size() > 0));
  const std::string g = readAll(glb);
  BOOST_TEST(g.compare(0, 4, "glTF") == 0);
  // The written GLB reads back with the same triangles and objects.
  Run back = run("inspect scene " + glb + " --json --voxel 0.05");
  BOOST_REQUIRE_MESSAGE(back.code == 0, back.err);
  json jb = json::parse(back.out);
  BOOST_TEST(jb["triangles"].get<int>() == j["triangles"].get<int>());
  BOOST_TEST(jb["objects"].size() == j["objects"].size());
  return j;
}
}  // namespace

BOOST_AUTO_TEST_CASE(three_rooms) {
  const std::string rooms = dataDir() + "/scenes/rooms/";
  json d = inspect(rooms + "drake_furnished_living_room.glb", "drake");
  BOOST_TEST(d["sdf"]["room"].get<bool>());
  BOOST_TEST(d["seats"].size() == 2u);  // sofa + stool
  BOOST_TEST(d["walkable_m2"].get<double>() > 15.0);
  json s = inspect(rooms + "drake_living_room_shell.glb", "shell");
  BOOST_TEST(s["seats"].size() == 0u);
  BOOST_TEST(s["walkable_m2"].get<double>() > d["walkable_m2"].get<double>());
  json k = inspect(rooms + "kenney_bedroom_6x4m.glb", "kenney");
  BOOST_TEST(k["beds"].size() == 1u);
  BOOST_TEST(k["seats"].size() >= 5u);
}

BOOST_AUTO_TEST_CASE(generated_rooms_with_and_without_data) {
  json p = inspect("--room 3 --parametric", "room3p");
  BOOST_TEST(p["generated"]["furniture"] == "parametric");
  BOOST_TEST(p["seats"].size() + p["beds"].size() > 0u);
  for (auto& s : p["seats"]) BOOST_TEST(s["approach_walkable"].get<bool>());
  json l = inspect("--room 3 --data " + dataDir(), "room3l");
  BOOST_TEST(l["generated"]["furniture"] == "library");
  Run bad = run("inspect scene --room 3 --data /nonexistent/data");
  BOOST_TEST(bad.code == 2);
  BOOST_TEST(bad.err.find("manifest.tsv") != std::string::npos);
}

BOOST_AUTO_TEST_CASE(bad_inputs_exit_2_with_one_line) {
  const std::string g = readAll(dataDir() + "/scenes/furniture/kenney/chair.glb");
  auto write = [](const std::string& p, const std::string& b) { std::ofstream(p, std::ios::binary) << b; };
  write(tmp("trunc.glb"), g.substr(0, g.size() / 2));
  write(tmp("garbage.ply"), "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\nnot numbers\n");
  write(tmp("range.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n");
  write(tmp("empty.obj"), "# nothing\n");
  for (const std::string f : {"trunc.glb", "garbage.ply", "range.obj", "empty.obj"}) {
    Run r = run("inspect scene " + tmp(f));
    BOOST_TEST(r.code == 2, f);
    BOOST_TEST(r.err.rfind("longmotion: error: " + tmp(f), 0) == 0, r.err);
    BOOST_TEST(std::count(r.err.begin(), r.err.end(), '\n') == 1, r.err);
  }
  Run b = run("inspect scene " + dataDir() + "/scenes/rooms/kenney_bedroom_6x4m.glb --voxel 0.005 --budget-mb 64");
  BOOST_TEST(b.code == 2);
  BOOST_TEST(b.err.find("budget") != std::string::npos, b.err);
  BOOST_TEST(std::count(b.err.begin(), b.err.end(), '\n') == 1);
}

BOOST_AUTO_TEST_CASE(bench_scene_json) {
  Run r = run("bench scene --json --repeat 1 --lookups 20000 --data " + dataDir());
  BOOST_REQUIRE_MESSAGE(r.code == 0, r.err);
  json j = json::parse(r.out);
  BOOST_TEST(j["sdf"]["build_s_best"].get<double>() > 0);
  BOOST_TEST(j["contact"]["samples"].get<int>() > 100000);
  BOOST_TEST(j["sdf"]["lookups_per_s"].get<double>() > 1e5);
  BOOST_TEST_MESSAGE(j.dump());
}
