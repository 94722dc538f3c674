// Scene import: OBJ / PLY (ascii + binary LE) / GLB with node transforms; bad files → one-line errors.
#define BOOST_TEST_MODULE scene_import
#include <boost/test/unit_test.hpp>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include "longmotion/scene.h"

using namespace lm;

namespace {
std::string dataDir() {
  const char* e = std::getenv("LONGMOTION_DATA");
  return e && *e ? std::string(e) : std::string(LM_SOURCE_DIR) + "/../shared/data";
}
std::string readAll(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}
/// Expects lm::Error whose message is one line starting with the input name and containing `what`.
void expectError(const std::string& bytes, const std::string& name, const std::string& what) {
  try {
    loadSceneFromMemory(bytes, name);
    BOOST_ERROR("no error for " << name);
  } catch (const Error& e) {
    const std::string m = e.what();
    BOOST_TEST_MESSAGE(m);
    BOOST_TEST(m.rfind(name, 0) == 0);
    BOOST_TEST(m.find('\n') == std::string::npos);
    BOOST_TEST(m.find(what) != std::string::npos, "'" << m << "' lacks '" << what << "'");
  }
}
const char* kCubeObj =
    "# cube as quads, two objects\n"
    "o chair_seat\n"
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
    "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n"
    "g table top\n"
    "v 2 0 0\nv 3 0 0\nv 3 0 1\n"
    "f -3/1/1 -1/2/2 -2/3/3\n";
}  // namespace

BOOST_AUTO_TEST_CASE(obj_objects_quads_negative_indices) {
  Scene s = loadSceneFromMemory(kCubeObj, "cube.obj");
  BOOST_TEST(s.triangles() == 13);
  BOOST_TEST(s.objects.size() == 2u);
  BOOST_TEST(s.objects[0].name == "chair_seat");
  BOOST_TEST(s.objects[0].category == "chair");
  BOOST_TEST(s.objects[0].triangleCount == 12);
  BOOST_TEST(s.objects[1].category == "table");
  BOOST_TEST(s.faceObject[12] == 1);
  Vec3 lo, hi;
  s.bounds(lo, hi);
  BOOST_TEST((hi - Vec3(3, 1, 1)).norm() < 1e-6f);
}

BOOST_AUTO_TEST_CASE(up_axis_and_scale) {
  ImportOptions o;
  o.up = 'z';
  o.scale = 2.0f;
  Scene s = loadSceneFromMemory("v 1 2 3\nv 2 2 3\nv 1 3 3\nf 1 2 3\n", "t.obj", o);
  // Z-up (x, y, z) → Y-up (x, z, −y), then × 2.
  Vec3 v0 = s.vertices.row(s.faces(0, 0)).transpose();
  BOOST_TEST((v0 - Vec3(2, 6, -4)).norm() < 1e-6f);
}

BOOST_AUTO_TEST_CASE(ply_ascii_and_binary_agree) {
  const char* ascii =
      "ply\nformat ascii 1.0\ncomment quad + tri\nelement vertex 5\nproperty float x\nproperty float y\n"
      "property float z\nproperty uchar red\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0 255\n1 0 0 0\n1 1 0 0\n0 1 0 0\n0.5 0.5 1 9\n4 0 1 2 3\n3 0 1 4\n";
  Scene a = loadSceneFromMemory(ascii, "a.ply");
  BOOST_TEST(a.triangles() == 3);
  std::string bin =
      "ply\nformat binary_little_endian 1.0\nelement vertex 5\nproperty double x\nproperty double y\n"
      "property double z\nproperty uchar red\nelement face 2\nproperty list uchar uint vertex_indices\nend_header\n";
  const double V[5][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0.5, 0.5, 1}};
  for (auto& v : V) {
    bin.append(reinterpret_cast<const char*>(v), 24);
    bin.push_back(char(7));
  }
  auto face = [&](std::initializer_list<uint32_t> ids) {
    bin.push_back(char(ids.size()));
    for (uint32_t i : ids) bin.append(reinterpret_cast<const char*>(&i), 4);
  };
  face({0, 1, 2, 3});
  face({0, 1, 4});
  Scene b = loadSceneFromMemory(bin, "b.ply");
  BOOST_TEST(b.triangles() == 3);
  BOOST_TEST((a.vertices - b.vertices).cwiseAbs().maxCoeff() < 1e-6f);
  BOOST_TEST((a.faces - b.faces).cwiseAbs().maxCoeff() == 0);
}

BOOST_AUTO_TEST_CASE(glb_node_transforms_match_layout) {
  Scene s = loadScene(dataDir() + "/scenes/rooms/kenney_bedroom_6x4m.glb");
  BOOST_TEST(s.objects.size() == 26u);
  auto find = [&](const std::string& n) -> const SceneObject& {
    for (auto& o : s.objects) if (o.name == n) return o;
    BOOST_FAIL("no object " << n);
    return s.objects[0];
  };
  // Layout: bedDouble at (1.2, 1.14) yaw 0, loungeSofa (4.2, 3.53) yaw 180, loungeChair (2.75, 2.5) yaw 90.
  const SceneObject& bed = find("bedDouble");
  BOOST_TEST(std::fabs(0.5f * (bed.boundsMin.x() + bed.boundsMax.x()) - 1.2f) < 0.05f);
  BOOST_TEST(bed.category == "bed");
  BOOST_TEST(bed.affordances.size() == 1u);
  BOOST_TEST(std::fabs(bed.affordances[0].height() - 0.53f) < 0.05f);
  const SceneObject& sofa = find("loungeSofa");
  BOOST_TEST(std::fabs(std::fabs(sofa.headingDeg) - 180.0f) < 0.01f);
  BOOST_TEST(std::fabs(0.5f * (sofa.boundsMin.x() + sofa.boundsMax.x()) - 4.2f) < 0.05f);
  const SceneObject& chair = find("loungeChair");
  BOOST_TEST(std::fabs(chair.headingDeg - 90.0f) < 0.01f);
  BOOST_TEST(chair.affordances.size() == 1u);
  BOOST_TEST(std::fabs(chair.affordances[0].headingDeg - 90.0f) < 0.01f);
  // Drake: sofa seat 0.5–0.57 m facing −Z at z ≈ 2.41.
  Scene d = loadScene(dataDir() + "/scenes/rooms/drake_furnished_living_room.glb");
  bool found = false;
  for (auto& o : d.objects)
    if (o.name == "sofa") {
      found = true;
      BOOST_REQUIRE(o.affordances.size() == 1u);
      BOOST_TEST(o.affordances[0].height() > 0.48f);
      BOOST_TEST(o.affordances[0].height() < 0.6f);
      BOOST_TEST(std::fabs(o.affordances[0].center.z() - 2.41f) < 0.15f);
    }
  BOOST_TEST(found);
}

BOOST_AUTO_TEST_CASE(bad_files_give_one_line_errors) {
  const std::string glb = readAll(dataDir() + "/scenes/furniture/kenney/chair.glb");
  BOOST_REQUIRE(glb.size() > 1000);
  expectError(glb.substr(0, glb.size() / 2), "truncated.glb", "truncated");
  std::string badMagic = glb;
  badMagic[0] = 'X';
  expectError(badMagic, "magic.glb", "not a GLB");
  expectError("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
              "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 zz\n",
              "garbage.ply", "non-numeric");
  expectError("\x01\x02garbage", "garbage2.ply", "not a PLY");
  expectError("ply\nformat binary_little_endian 1.0\nelement vertex 1000\nproperty float x\nproperty float y\n"
              "property float z\nend_header\n\x01\x02\x03",
              "short.ply", "truncated");
  expectError("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", "range.obj", "out of range");
  expectError("v 0 0 0\nv 1 0 0\nv 0 1 0\n", "empty.obj", "no triangles");
  expectError("v 0 0 0\nv 0 0 0\nv 0 0 0\nf 1 2 3\n", "degenerate.obj", "no triangles");
  expectError("solid x\n", "model.stl", "unknown scene format");
  BOOST_CHECK_THROW(loadScene("/nonexistent/room.glb"), Error);
}
