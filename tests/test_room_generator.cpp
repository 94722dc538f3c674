// RoomGenerator (parametric and library) + WalkableMap.
#define BOOST_TEST_MODULE room_generator
#include <boost/test/unit_test.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "longmotion/room_generator.h"
#include "longmotion/scene_sdf.h"
#include "longmotion/walkable_map.h"

using namespace lm;

namespace {
std::string dataDir() {
  const char* e = std::getenv("LONGMOTION_DATA");
  return e && *e ? std::string(e) : std::string(LM_SOURCE_DIR) + "/../shared/data";
}
bool isFurniture(const SceneObject& o) { return o.category != "floor" && o.category != "wall"; }

void checkRoom(const GeneratedRoom& r, bool library) {
  BOOST_TEST(r.width >= 3.0f);
  BOOST_TEST(r.width <= 8.0f);
  BOOST_TEST(r.depth >= 3.0f);
  BOOST_TEST(r.depth <= 8.0f);
  BOOST_TEST(r.libraryFurniture == library);
  int seats = 0, furniture = 0;
  std::vector<const SceneObject*> f;
  for (auto& o : r.scene.objects) {
    if (!isFurniture(o)) continue;
    ++furniture;
    f.push_back(&o);
    BOOST_TEST(!o.category.empty());
    // Inside the room interior.
    BOOST_TEST(o.boundsMin.x() > -1e-3f);
    BOOST_TEST(o.boundsMin.z() > -1e-3f);
    BOOST_TEST(o.boundsMax.x() < r.width + 1e-3f);
    BOOST_TEST(o.boundsMax.z() < r.depth + 1e-3f);
    BOOST_TEST(o.boundsMin.y() > -1e-3f);
    for (auto& a : o.affordances) {
      ++seats;
      BOOST_TEST(a.height() > 0.25f);
      BOOST_TEST(a.height() < 0.95f);
    }
  }
  BOOST_TEST(furniture >= 2);
  BOOST_TEST(seats >= 1);
  // Rotated footprints are placed with AABB gaps, so mesh bounds never overlap.
  for (size_t i = 0; i < f.size(); ++i)
    for (size_t j = i + 1; j < f.size(); ++j) {
      const bool ov = f[i]->boundsMin.x() < f[j]->boundsMax.x() - 1e-3f && f[j]->boundsMin.x() < f[i]->boundsMax.x() - 1e-3f &&
                      f[i]->boundsMin.z() < f[j]->boundsMax.z() - 1e-3f && f[j]->boundsMin.z() < f[i]->boundsMax.z() - 1e-3f;
      BOOST_TEST(!ov, f[i]->name << " overlaps " << f[j]->name);
    }
  // Corridors: the door point and every approach point lie in one walkable component.
  SceneSDF sdf = SceneSDF::build(r.scene);
  BOOST_TEST(sdf.isRoom());
  WalkableMap w = WalkableMap::build(sdf);
  BOOST_TEST(w.area() > 1.0);
  int comp = -2;
  for (auto& t : r.targets) {
    float x, z;
    BOOST_REQUIRE(w.nearestWalkable(t.x(), t.z(), x, z));
    BOOST_TEST(std::hypot(x - t.x(), z - t.z()) < 0.15f, "target " << t.transpose() << " is far from walkable floor");
    const int c = w.componentAt(x, z);
    if (comp == -2) comp = c;
    BOOST_TEST(c == comp);
  }
  // Solid inside a seat, free above it, solid outside the walls and below the floor.
  for (auto* o : f)
    for (auto& a : o->affordances) {
      BOOST_TEST(sdf.distance(a.center - Vec3(0, 0.03f, 0)) < 0.005f, o->name);
      BOOST_TEST(sdf.distance(a.center + Vec3(0, 0.25f, 0)) > 0.1f, o->name);
    }
  BOOST_TEST(sdf.distance(Vec3(r.width / 2, -0.05f, r.depth / 2)) < 0);
}
}  // namespace

BOOST_AUTO_TEST_CASE(parametric_rooms) {
  for (std::uint64_t seed : {1u, 2u, 3u, 4u, 5u}) {
    RoomOptions o;
    o.seed = seed;
    GeneratedRoom r = generateRoom(o);
    BOOST_TEST_CONTEXT("seed " << seed) checkRoom(r, false);
  }
}

BOOST_AUTO_TEST_CASE(same_seed_same_room) {
  RoomOptions o;
  o.seed = 42;
  GeneratedRoom a = generateRoom(o), b = generateRoom(o);
  BOOST_TEST(a.scene.vertices.rows() == b.scene.vertices.rows());
  BOOST_TEST((a.scene.vertices - b.scene.vertices).cwiseAbs().maxCoeff() == 0.0f);
  o.seed = 43;
  GeneratedRoom c = generateRoom(o);
  BOOST_TEST((c.scene.vertices.rows() != a.scene.vertices.rows() || c.width != a.width || c.depth != a.depth));
}

BOOST_AUTO_TEST_CASE(library_rooms) {
  const std::string dir = dataDir() + "/scenes/furniture";
  BOOST_REQUIRE(std::filesystem::exists(dir + "/manifest.tsv"));
  for (std::uint64_t seed : {1u, 7u}) {
    RoomOptions o;
    o.seed = seed;
    o.furnitureDir = dir;
    GeneratedRoom r = generateRoom(o);
    BOOST_TEST_CONTEXT("library seed " << seed) checkRoom(r, true);
  }
  RoomOptions bad;
  bad.furnitureDir = "/nonexistent";
  BOOST_CHECK_THROW(generateRoom(bad), Error);
}

BOOST_AUTO_TEST_CASE(walkable_map_basics) {
  // Empty 4 × 3 m room: walkable = interior shrunk by the radius.
  Scene s;
  s.source = "box room";
  RoomOptions o;
  o.seed = 9;
  GeneratedRoom r = generateRoom(o);
  // Keep only floor and walls.
  Scene shell;
  shell.source = "shell";
  for (size_t i = 0; i < r.scene.objects.size(); ++i) {
    const auto& ob = r.scene.objects[i];
    if (ob.category != "floor" && ob.category != "wall") continue;
    Scene part;
    part.vertices = r.scene.vertices;
    part.faces = r.scene.faces.middleRows(ob.firstTriangle, ob.triangleCount);
    part.faceObject.assign(size_t(ob.triangleCount), 0);
    SceneObject so = ob;
    so.firstTriangle = 0;
    part.objects.push_back(so);
    shell.append(part);
  }
  SceneSDF sdf = SceneSDF::build(shell);
  WalkableMap w = WalkableMap::build(sdf);
  const double expect = double(r.width - 0.4f) * double(r.depth - 0.4f);
  BOOST_TEST_MESSAGE("walkable " << w.area() << " expected about " << expect);
  BOOST_TEST(std::fabs(w.area() - expect) < 0.06 * expect);
  BOOST_TEST(w.components() >= 1);
  BOOST_TEST(!w.walkableAt(0.1f, 0.1f));
  BOOST_TEST(w.walkableAt(r.width / 2, r.depth / 2));
  float x, z;
  BOOST_TEST(w.nearestWalkable(-1.0f, r.depth / 2, x, z));
  BOOST_TEST(x < 0.35f);
}
