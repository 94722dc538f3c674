// Planner: routes around obstacles on the walkable map, unreachable and
// blocked endpoints, sub-goal spacing and headings, sit targets on seat affordances, determinism.
#define BOOST_TEST_MODULE planner
#include <boost/test/unit_test.hpp>

#include <cmath>
#include <functional>

#include "longmotion/planner.h"
#include "longmotion/room_generator.h"
#include "longmotion/scene_sdf.h"

using namespace lm;

namespace {
/// Box room: floor slab, four walls around x ∈ [0, w], z ∈ [0, d], plus the given solid boxes.
Scene boxRoom(float w, float d, const std::vector<std::pair<Vec3, Vec3>>& boxes) {
  Scene s;
  s.source = "test room";
  std::vector<Vec3> v;
  std::vector<Eigen::Vector3i> f;
  std::vector<std::pair<Vec3, Vec3>> all = {
      {Vec3(-0.1f, -0.1f, -0.1f), Vec3(w + 0.1f, 0.f, d + 0.1f)},  // floor
      {Vec3(-0.1f, 0.f, -0.1f), Vec3(w + 0.1f, 2.5f, 0.f)},       // walls
      {Vec3(-0.1f, 0.f, d), Vec3(w + 0.1f, 2.5f, d + 0.1f)},
      {Vec3(-0.1f, 0.f, 0.f), Vec3(0.f, 2.5f, d)},
      {Vec3(w, 0.f, 0.f), Vec3(w + 0.1f, 2.5f, d)}};
  all.insert(all.end(), boxes.begin(), boxes.end());
  for (size_t b = 0; b < all.size(); ++b) {
    const int f0 = int(f.size());
    appendBoxMesh(all[b].first, all[b].second, v, f);
    SceneObject o;
    o.name = "box" + std::to_string(b);
    o.category = b == 0 ? "floor" : b < 5 ? "wall" : "cabinet";
    o.firstTriangle = f0;
    o.triangleCount = int(f.size()) - f0;
    s.objects.push_back(o);
    s.faceObject.resize(f.size(), int(b));
  }
  s.vertices.resize(Eigen::Index(v.size()), 3);
  for (size_t i = 0; i < v.size(); ++i) s.vertices.row(Eigen::Index(i)) = v[i].transpose();
  s.faces.resize(Eigen::Index(f.size()), 3);
  for (size_t i = 0; i < f.size(); ++i) s.faces.row(Eigen::Index(i)) = f[i].transpose();
  s.updateObjectBounds();
  return s;
}

WalkableMap mapOf(const Scene& s) {
  SdfOptions so;
  so.voxel = 0.05f;
  return WalkableMap::build(SceneSDF::build(s, so));
}

/// Every point along the polyline (1 cm steps) is on a walkable cell.
bool staysWalkable(const WalkableMap& m, const PlannedPath& p) {
  for (size_t q = 0; q + 1 < p.points.size(); ++q) {
    const FloorXZ a = p.points[q], b = p.points[q + 1];
    const int n = std::max(1, int(std::ceil((b - a).norm() / 0.01f)));
    for (int u = 0; u <= n; ++u) {
      const FloorXZ x = a + (b - a) * (float(u) / float(n));
      if (!m.walkableAt(x.x(), x.y())) return false;
    }
  }
  return true;
}

// 6 × 4 m room; a 0.4 m thick partition from the z = 0 wall up to z = 2.6 leaves a 1.4 m gap.
const WalkableMap& partitionMap() {
  static const WalkableMap m = mapOf(boxRoom(6.f, 4.f, {{Vec3(2.8f, 0.f, 0.f), Vec3(3.2f, 1.2f, 2.6f)}}));
  return m;
}

float angleDiff(float a, float b) {
  float d = std::fmod(a - b + 540.f, 360.f) - 180.f;
  return std::abs(d);
}

bool throwsWith(const std::function<void()>& f, const std::vector<std::string>& parts) {
  try {
    f();
  } catch (const Error& e) {
    const std::string w = e.what();
    for (auto& p : parts)
      if (w.find(p) == std::string::npos) {
        BOOST_TEST_MESSAGE("message lacks '" << p << "': " << w);
        return false;
      }
    return true;
  }
  return false;
}
}  // namespace

BOOST_AUTO_TEST_CASE(routes_around_an_obstacle_on_walkable_cells) {
  const WalkableMap& m = partitionMap();
  const FloorXZ a(1.0f, 1.0f), b(5.0f, 1.0f);
  const PlannedPath p = planPath(m, a, b);
  BOOST_REQUIRE(p.points.size() >= 3);  // cannot be the straight line through the partition
  BOOST_TEST((p.points.front() - a).norm() < 1e-6f);
  BOOST_TEST((p.points.back() - b).norm() < 1e-6f);
  BOOST_TEST(staysWalkable(m, p));
  // Around the partition's end (z = 2.6 + body radius): the shortest such route is
  // 2 · |(2, 1.8)| ≈ 5.4 m; the clearance cost may add a little, never a detour.
  float maxZ = 0;
  for (auto& q : p.points) maxZ = std::max(maxZ, q.y());
  BOOST_TEST(maxZ > 2.8f);
  BOOST_TEST(p.length > 5.3f);
  BOOST_TEST(p.length < 6.5f);
  float sum = 0;
  for (size_t q = 1; q < p.points.size(); ++q) sum += (p.points[q] - p.points[q - 1]).norm();
  BOOST_TEST(std::abs(sum - p.length) < 1e-4f);
  BOOST_TEST(p.points.size() <= 8);  // shortcuts leave a few corners, not the cell staircase
  // The clearance cost keeps the route farther from the partition than the shortest path does.
  PlannerOptions shortest;
  shortest.clearanceWeight = 0;
  const PlannedPath s = planPath(m, a, b, shortest);
  BOOST_TEST(staysWalkable(m, s));
  BOOST_TEST(s.length <= p.length + 1e-4f);
  BOOST_TEST(p.minClearance >= s.minClearance);
  BOOST_TEST(p.minClearance > 0.15f);
  // Unshortcut grid path: also walkable, longer or equal.
  PlannerOptions raw;
  raw.shortcut = false;
  const PlannedPath r = planPath(m, a, b, raw);
  BOOST_TEST(staysWalkable(m, r));
  BOOST_TEST(r.points.size() > p.points.size());
  BOOST_TEST(r.length >= p.length - 1e-4f);
}

BOOST_AUTO_TEST_CASE(straight_when_the_way_is_free) {
  const WalkableMap& m = partitionMap();
  const PlannedPath p = planPath(m, FloorXZ(0.8f, 3.3f), FloorXZ(5.2f, 3.3f));
  BOOST_TEST(p.points.size() == 2u);
  BOOST_TEST(std::abs(p.length - 4.4f) < 1e-4f);
}

BOOST_AUTO_TEST_CASE(unreachable_and_blocked_endpoints_give_clear_errors) {
  // An enclosure (four 0.1 m walls around [3.5, 5.5] × [1, 3]) in a 6 × 4 m room.
  const WalkableMap m = mapOf(boxRoom(6.f, 4.f,
                                      {{Vec3(3.5f, 0.f, 1.0f), Vec3(5.5f, 1.0f, 1.1f)},
                                       {Vec3(3.5f, 0.f, 2.9f), Vec3(5.5f, 1.0f, 3.0f)},
                                       {Vec3(3.5f, 0.f, 1.0f), Vec3(3.6f, 1.0f, 3.0f)},
                                       {Vec3(5.4f, 0.f, 1.0f), Vec3(5.5f, 1.0f, 3.0f)}}));
  BOOST_REQUIRE(m.walkableAt(4.5f, 2.0f));  // the inside is walkable, just closed off
  BOOST_TEST(throwsWith([&] { planPath(m, FloorXZ(1.f, 2.f), FloorXZ(4.5f, 2.f)); },
                        {"end (4.50, 2.00) is not reachable from start (1.00, 2.00)", "m²"}));
  // Start inside furniture (the partition of the other room): names start and the nearest point.
  const WalkableMap& pm = partitionMap();
  BOOST_TEST(throwsWith([&] { planPath(pm, FloorXZ(3.0f, 1.0f), FloorXZ(5.f, 1.f)); },
                        {"start (3.00, 1.00) is not walkable", "nearest walkable point", "m away"}));
  BOOST_TEST(throwsWith([&] { planPath(pm, FloorXZ(1.0f, 1.0f), FloorXZ(3.0f, 2.0f)); }, {"end (3.00, 2.00) is not walkable"}));
  // Off the floor entirely.
  BOOST_TEST(throwsWith([&] { planPath(pm, FloorXZ(-3.f, 1.f), FloorXZ(1.f, 1.f)); }, {"start (-3.00, 1.00) is not walkable"}));
  PlannerOptions bad;
  bad.clearanceRange = 0;
  BOOST_CHECK_THROW(planPath(pm, FloorXZ(1.f, 1.f), FloorXZ(5.f, 1.f), bad), Error);
}

BOOST_AUTO_TEST_CASE(subgoal_spacing_and_headings) {
  // Straight along +X: 5 m → 4 pieces of 1.25 m, all facing +X (90°).
  PlannedPath s;
  s.points = {FloorXZ(0, 0), FloorXZ(5, 0)};
  s.length = 5;
  auto g = placeSubgoals(s);
  BOOST_REQUIRE(g.size() == 4u);
  for (size_t i = 0; i < g.size(); ++i) {
    BOOST_TEST(std::abs(g[i].position.x() - 1.25f * float(i + 1)) < 1e-4f);
    BOOST_TEST(angleDiff(g[i].headingDeg, 90.f) < 1e-3f);
  }
  BOOST_TEST((g.back().position - FloorXZ(5, 0)).norm() == 0.f);
  // L-shaped: +X for 3 m then +Z for 3 m; spacing within range along the arc, the last at the
  // end facing +Z (0°), the first facing +X, and the one at the corner between the two.
  PlannedPath l;
  l.points = {FloorXZ(0, 0), FloorXZ(3, 0), FloorXZ(3, 3)};
  l.length = 6;
  g = placeSubgoals(l);
  BOOST_REQUIRE(g.size() == 4u);  // 6 / 1.6 → 4 pieces of 1.5 m
  float prevArc = 0;
  for (auto& x : g) {
    const float arc = x.position.y() > 1e-6f ? 3.f + x.position.y() : x.position.x();
    BOOST_TEST(arc - prevArc >= 1.0f - 1e-4f);
    BOOST_TEST(arc - prevArc <= 1.6f + 1e-4f);
    prevArc = arc;
  }
  BOOST_TEST(angleDiff(g[0].headingDeg, 90.f) < 1e-3f);
  BOOST_TEST(angleDiff(g[1].headingDeg, 45.f) < 1e-3f);  // exactly at the corner (arc 3.0)
  BOOST_TEST(angleDiff(g[3].headingDeg, 0.f) < 1e-3f);
  BOOST_TEST((g.back().position - FloorXZ(3, 3)).norm() == 0.f);
  // Facing −Z and −X.
  PlannedPath back;
  back.points = {FloorXZ(0, 0), FloorXZ(0, -2)};
  BOOST_TEST(angleDiff(placeSubgoals(back).back().headingDeg, 180.f) < 1e-3f);
  back.points = {FloorXZ(0, 0), FloorXZ(-2, 0)};
  BOOST_TEST(angleDiff(placeSubgoals(back).back().headingDeg, -90.f) < 1e-3f);
  // Configurable range; short paths give the single end sub-goal.
  SubgoalOptions o;
  o.minSpacing = 0.5f;
  o.maxSpacing = 0.8f;
  g = placeSubgoals(s, o);
  BOOST_TEST(g.size() == 7u);  // 5 / 0.8 → 7 pieces of 0.714 m
  PlannedPath shortPath;
  shortPath.points = {FloorXZ(1, 1), FloorXZ(1.5f, 1)};
  BOOST_TEST(placeSubgoals(shortPath).size() == 1u);
  // Bad input.
  BOOST_CHECK_THROW(placeSubgoals(PlannedPath{}), Error);
  o.minSpacing = 2.f;
  BOOST_CHECK_THROW(placeSubgoals(s, o), Error);
}

BOOST_AUTO_TEST_CASE(planned_route_subgoals_are_walkable_and_within_range) {
  const WalkableMap& m = partitionMap();
  const PlannedPath p = planPath(m, FloorXZ(1.0f, 1.0f), FloorXZ(5.0f, 1.0f));
  const auto g = placeSubgoals(p);
  BOOST_REQUIRE(g.size() >= 4u);
  FloorXZ prev(1.0f, 1.0f);
  for (auto& x : g) {
    BOOST_TEST(m.walkableAt(x.position.x(), x.position.y()));
    BOOST_TEST((x.position - prev).norm() <= 1.6f + 1e-4f);  // chord ≤ arc ≤ max spacing
    prev = x.position;
  }
  BOOST_TEST((g.back().position - FloorXZ(5.0f, 1.0f)).norm() == 0.f);
  BOOST_TEST(angleDiff(g.back().headingDeg, 180.f) < 60.f);  // arriving from the gap, heading down (−Z)
}

BOOST_AUTO_TEST_CASE(sit_target_on_a_constructed_seat) {
  const WalkableMap& m = partitionMap();
  // A 0.5 × 0.5 m seat at (1.0, 3.6), top 0.45 m, facing −Z (180°): its front edge is z = 3.35.
  Affordance a;
  a.kind = Affordance::Kind::Seat;
  a.center = Vec3(1.0f, 0.45f, 3.6f);
  a.halfWidth = 0.25f;
  a.halfDepth = 0.25f;
  a.headingDeg = 180.f;
  const SitTarget t = sitTarget(a, m);
  BOOST_TEST(std::abs(t.seated.x() - 1.0f) < 1e-5f);
  BOOST_TEST(std::abs(t.seated.y() - 3.5f) < 1e-5f);  // 0.15 m behind the front edge
  BOOST_TEST(t.headingDeg == 180.f);
  BOOST_TEST(t.seatHeight == 0.45f);
  BOOST_TEST(m.walkableAt(t.approach.x(), t.approach.y()));
  BOOST_TEST(t.approach.y() <= 3.35f - 0.40f + 1e-4f);  // in front of the edge (−Z side)
  BOOST_TEST(angleDiff(t.approachHeadingDeg, 180.f) < 1e-3f);
  // Reachable from elsewhere in the room.
  BOOST_TEST(staysWalkable(m, planPath(m, FloorXZ(5.f, 1.f), t.approach)));
  // A bed top is not a seat; a seat facing into a wall has no standing point.
  Affordance bed = a;
  bed.kind = Affordance::Kind::BedTop;
  BOOST_TEST(throwsWith([&] { sitTarget(bed, m); }, {"not a seat"}));
  Affordance wall = a;
  wall.headingDeg = 0.f;  // facing +Z, the wall 0.15 m ahead
  BOOST_TEST(throwsWith([&] { sitTarget(wall, m); }, {"no walkable standing point"}));
}

BOOST_AUTO_TEST_CASE(generated_room_sit_route_is_deterministic) {
  RoomOptions ro;
  ro.seed = 3;
  const GeneratedRoom room = generateRoom(ro);
  SdfOptions so;
  so.voxel = 0.05f;
  const WalkableMap m = WalkableMap::build(SceneSDF::build(room.scene, so));
  float dx = 0, dz = 0;
  BOOST_REQUIRE(m.nearestWalkable(room.targets.front().x(), room.targets.front().z(), dx, dz));
  const FloorXZ door(dx, dz);
  int seats = 0;
  for (const SceneObject& o : room.scene.objects)
    for (const Affordance& a : o.affordances) {
      if (a.kind != Affordance::Kind::Seat) continue;
      ++seats;
      const SitTarget t = sitTarget(a, m);
      BOOST_TEST(m.walkableAt(t.approach.x(), t.approach.y()), o.name);
      const float h = a.headingDeg * 3.14159265f / 180.f;
      const FloorXZ fwd(std::sin(h), std::cos(h)), c(a.center.x(), a.center.z());
      BOOST_TEST((t.approach - c).dot(fwd) > a.halfDepth, o.name);  // in front of the seat
      BOOST_TEST(std::abs((t.seated - c).dot(fwd)) <= a.halfDepth + 1e-4f, o.name);  // over the seat
      const PlannedPath p = planPath(m, door, t.approach);
      BOOST_TEST(staysWalkable(m, p), o.name);
      const auto g = placeSubgoals(p);
      BOOST_TEST((g.back().position - t.approach).norm() == 0.f);
      // Same input → same route, bit for bit.
      const PlannedPath q = planPath(m, door, t.approach);
      BOOST_REQUIRE(q.points.size() == p.points.size());
      for (size_t i = 0; i < p.points.size(); ++i) BOOST_TEST((q.points[i] - p.points[i]).norm() == 0.f);
    }
  BOOST_TEST(seats >= 1);
}
