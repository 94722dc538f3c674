// SceneSDF against brute-force exact signed distance.
#define BOOST_TEST_MODULE scene_sdf
#include <boost/test/unit_test.hpp>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <random>

#include "longmotion/scene.h"
#include "longmotion/scene_sdf.h"

using namespace lm;

namespace {

std::string dataDir() {
  const char* e = std::getenv("LONGMOTION_DATA");
  return e && *e ? std::string(e) : std::string(LM_SOURCE_DIR) + "/../shared/data";
}

// Independent double-precision closest distance (projection + edge clamping).
double segDist(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  Eigen::Vector3d ab = b - a;
  double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
  return (a + t * ab - p).norm();
}
double triDist(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  Eigen::Vector3d n = (b - a).cross(c - a);
  double nn = n.squaredNorm();
  Eigen::Vector3d q = p - n * (n.dot(p - a) / nn);
  // Barycentric inside test of the projection.
  double u = n.dot((b - a).cross(q - a)), v = n.dot((c - b).cross(q - b)), w = n.dot((a - c).cross(q - c));
  if (u >= 0 && v >= 0 && w >= 0) return (q - p).norm();
  return std::min({segDist(p, a, b), segDist(p, b, c), segDist(p, c, a)});
}
double bruteUnsigned(const Scene& s, const Eigen::Vector3d& p) {
  double best = 1e30;
  for (Eigen::Index f = 0; f < s.faces.rows(); ++f)
    best = std::min(best, triDist(p, s.vertices.row(s.faces(f, 0)).transpose().cast<double>(),
                                  s.vertices.row(s.faces(f, 1)).transpose().cast<double>(),
                                  s.vertices.row(s.faces(f, 2)).transpose().cast<double>()));
  return best;
}
// Generalized winding number (solid angles, Van Oosterom–Strackee).
double winding(const Scene& s, const Eigen::Vector3d& p) {
  double w = 0;
  for (Eigen::Index f = 0; f < s.faces.rows(); ++f) {
    Eigen::Vector3d a = s.vertices.row(s.faces(f, 0)).transpose().cast<double>() - p;
    Eigen::Vector3d b = s.vertices.row(s.faces(f, 1)).transpose().cast<double>() - p;
    Eigen::Vector3d c = s.vertices.row(s.faces(f, 2)).transpose().cast<double>() - p;
    double la = a.norm(), lb = b.norm(), lc = c.norm();
    double num = a.dot(b.cross(c));
    double den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    w += 2.0 * std::atan2(num, den);
  }
  return w / (4.0 * M_PI);
}

void addQuad(std::vector<Vec3>& v, std::vector<Eigen::Vector3i>& f, Vec3 a, Vec3 b, Vec3 c, Vec3 d) {
  int o = int(v.size());
  v.insert(v.end(), {a, b, c, d});
  f.emplace_back(o, o + 1, o + 2);
  f.emplace_back(o, o + 2, o + 3);
}
Scene makeScene(const std::vector<Vec3>& v, const std::vector<Eigen::Vector3i>& f, const std::string& name) {
  Scene s;
  s.source = name;
  s.vertices.resize(Eigen::Index(v.size()), 3);
  for (size_t i = 0; i < v.size(); ++i) s.vertices.row(Eigen::Index(i)) = v[i].transpose();
  s.faces.resize(Eigen::Index(f.size()), 3);
  for (size_t i = 0; i < f.size(); ++i) s.faces.row(Eigen::Index(i)) = f[i].transpose();
  s.faceObject.assign(f.size(), 0);
  SceneObject o;
  o.name = name;
  o.triangleCount = int(f.size());
  s.objects.push_back(o);
  s.updateObjectBounds();
  return s;
}
// Axis-aligned box with outward normals; `skipTop` leaves the +Y face out.
void addBox(std::vector<Vec3>& v, std::vector<Eigen::Vector3i>& f, Vec3 lo, Vec3 hi, bool skipTop = false) {
  auto P = [&](int x, int y, int z) { return Vec3(x ? hi.x() : lo.x(), y ? hi.y() : lo.y(), z ? hi.z() : lo.z()); };
  addQuad(v, f, P(0, 0, 0), P(0, 0, 1), P(0, 1, 1), P(0, 1, 0));  // -x
  addQuad(v, f, P(1, 0, 0), P(1, 1, 0), P(1, 1, 1), P(1, 0, 1));  // +x
  addQuad(v, f, P(0, 0, 0), P(1, 0, 0), P(1, 0, 1), P(0, 0, 1));  // -y
  if (!skipTop) addQuad(v, f, P(0, 1, 0), P(0, 1, 1), P(1, 1, 1), P(1, 1, 0));  // +y
  addQuad(v, f, P(0, 0, 0), P(0, 1, 0), P(1, 1, 0), P(1, 0, 0));  // -z
  addQuad(v, f, P(0, 0, 1), P(1, 0, 1), P(1, 1, 1), P(0, 1, 1));  // +z
}

struct Stats { int n = 0, checkedSign = 0, signErrors = 0, skipped = 0; double maxErr = 0, meanErr = 0; };

// truthSign(p) returns -1 inside, +1 outside, 0 = ambiguous (skipped).
Stats compare(const Scene& s, const SceneSDF& sdf, int count, unsigned seed,
              const std::function<int(const Eigen::Vector3d&)>& truthSign, float shrink = 0.8f,
              const std::function<double(const Eigen::Vector3d&, double)>& adjust = nullptr) {
  Vec3 lo, hi;
  s.bounds(lo, hi);
  const Vec3 m = Vec3::Constant(0.1f * shrink);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> U(0, 1);
  Stats st;
  const double h = sdf.voxel();
  while (st.n < count) {
    Vec3 p;
    for (int a = 0; a < 3; ++a) p[a] = lo[a] - m[a] + U(rng) * (hi[a] - lo[a] + 2 * m[a]);
    Eigen::Vector3d pd = p.cast<double>();
    int sg = truthSign(pd);
    if (sg == 0) { ++st.skipped; continue; }
    double ud = bruteUnsigned(s, pd);
    if (adjust) ud = adjust(pd, ud);
    double truth = sg * ud;
    double v = sdf.distance(p);
    double err = std::fabs(v - truth);
    if (err > sdf.voxel() && st.maxErr <= sdf.voxel())
      BOOST_TEST_MESSAGE("  worst so far at " << p.transpose() << ": sdf " << v << " truth " << truth);
    st.maxErr = std::max(st.maxErr, err);
    st.meanErr += err;
    if (ud > h) {
      ++st.checkedSign;
      if ((v < 0) != (truth < 0)) ++st.signErrors;
    }
    ++st.n;
  }
  st.meanErr /= st.n;
  return st;
}

void report(const char* what, const Stats& st, const SceneSDF& sdf) {
  BOOST_TEST_MESSAGE(what << ": " << st.n << " points, max |err| " << st.maxErr * 1000 << " mm, mean "
                          << st.meanErr * 1000 << " mm, sign errors " << st.signErrors << "/" << st.checkedSign
                          << ", skipped ambiguous " << st.skipped << ", grid " << sdf.nx() << "x" << sdf.ny() << "x"
                          << sdf.nz() << ", build " << sdf.buildSeconds() << " s, room " << sdf.isRoom());
  BOOST_TEST(st.maxErr <= sdf.voxel() + 1e-6);
  BOOST_TEST(st.signErrors == 0);
}

}  // namespace

BOOST_AUTO_TEST_CASE(box_matches_brute_force) {
  std::vector<Vec3> v;
  std::vector<Eigen::Vector3i> f;
  addBox(v, f, Vec3(-0.31f, 0.05f, -0.23f), Vec3(0.27f, 0.61f, 0.43f));
  Scene s = makeScene(v, f, "box");
  SceneSDF sdf = SceneSDF::build(s);
  BOOST_TEST(!sdf.isRoom());
  auto st = compare(s, sdf, 10000, 1, [](const Eigen::Vector3d& p) {
    bool in = p.x() > -0.31 && p.x() < 0.27 && p.y() > 0.05 && p.y() < 0.61 && p.z() > -0.23 && p.z() < 0.43;
    return in ? -1 : 1;
  });
  report("box", st, sdf);
  // Gradient points away from the surface and has unit length away from edges.
  Vec3 gr;
  float d = sdf.distance(Vec3(0.0f, 0.3f, 0.6f), gr);
  BOOST_TEST(std::fabs(d - 0.17f) < 0.01f);
  BOOST_TEST(gr.z() > 0.95f);
  d = sdf.distance(Vec3(0.0f, 0.3f, 0.1f), gr);
  BOOST_TEST(d < 0);
  BOOST_TEST(std::fabs(gr.norm() - 1.0f) < 0.05f);
}

BOOST_AUTO_TEST_CASE(closed_sphere_matches_brute_force) {
  std::vector<Vec3> v;
  std::vector<Eigen::Vector3i> f;
  const int nu = 48, nv = 24;
  const float r = 0.37f;
  const Vec3 c(0.1f, 0.5f, -0.05f);
  v.push_back(c + Vec3(0, r, 0));
  for (int i = 1; i < nv; ++i)
    for (int j = 0; j < nu; ++j) {
      float th = float(M_PI) * i / nv, ph = 2 * float(M_PI) * j / nu;
      v.push_back(c + r * Vec3(std::sin(th) * std::cos(ph), std::cos(th), std::sin(th) * std::sin(ph)));
    }
  v.push_back(c - Vec3(0, r, 0));
  auto id = [&](int i, int j) { return 1 + (i - 1) * nu + (j % nu); };
  for (int j = 0; j < nu; ++j) f.emplace_back(0, id(1, j + 1), id(1, j));
  for (int i = 1; i + 1 < nv; ++i)
    for (int j = 0; j < nu; ++j) {
      f.emplace_back(id(i, j), id(i, j + 1), id(i + 1, j + 1));
      f.emplace_back(id(i, j), id(i + 1, j + 1), id(i + 1, j));
    }
  const int last = int(v.size()) - 1;
  for (int j = 0; j < nu; ++j) f.emplace_back(last, id(nv - 1, j), id(nv - 1, j + 1));
  Scene s = makeScene(v, f, "sphere");
  BOOST_TEST(std::fabs(winding(s, c.cast<double>()) - 1.0) < 1e-6);  // closed, outward
  SceneSDF sdf = SceneSDF::build(s);
  auto st = compare(s, sdf, 10000, 2, [&](const Eigen::Vector3d& p) { return winding(s, p) > 0.5 ? -1 : 1; });
  report("sphere", st, sdf);
}

BOOST_AUTO_TEST_CASE(open_mesh_floor_and_open_box) {
  // A 3 m × 3 m single-sided floor plane at y = 0 (normal +Y) and an open-topped box (5 faces,
  // outward normals) standing on it. Truth: below the floor and inside the box are inside.
  std::vector<Vec3> v;
  std::vector<Eigen::Vector3i> f;
  addQuad(v, f, Vec3(-1.5f, 0, -1.5f), Vec3(-1.5f, 0, 1.5f), Vec3(1.5f, 0, 1.5f), Vec3(1.5f, 0, -1.5f));
  const Vec3 blo(-0.41f, 0.0f, -0.33f), bhi(0.37f, 0.47f, 0.29f);
  addBox(v, f, blo, bhi, /*skipTop=*/true);
  Scene s = makeScene(v, f, "open");
  SceneSDF sdf = SceneSDF::build(s);
  BOOST_TEST(sdf.isRoom());
  BOOST_TEST(std::fabs(sdf.floorY()) < 1e-4f);
  const double h = sdf.voxel();
  auto st = compare(s, sdf, 10000, 3, [&](const Eigen::Vector3d& p) {
    // Truth is discontinuous at the box's missing lid and at the floor's outer edge (outside the
    // floor counts as outside the walls): skip points within 1.5 voxels of those.
    if (std::fabs(p.y() - bhi.y()) < 1.5 * h && p.x() > blo.x() - h && p.x() < bhi.x() + h &&
        p.z() > blo.z() - h && p.z() < bhi.z() + h)
      return 0;
    if (std::fabs(p.x()) > 1.5 - 1.5 * h || std::fabs(p.z()) > 1.5 - 1.5 * h) return 0;
    bool inBox = p.x() > blo.x() && p.x() < bhi.x() && p.y() < bhi.y() && p.z() > blo.z() && p.z() < bhi.z();
    return (p.y() < 0 || inBox) ? -1 : 1;
  }, 0.8f, [](const Eigen::Vector3d& p, double d) {
    // The floor's outline acts as the room's wall above the floor.
    return p.y() >= 0 ? std::min(d, 1.5 - std::max(std::fabs(p.x()), std::fabs(p.z()))) : d;
  });
  report("floor + open box", st, sdf);
  // Outside the floor footprint counts as inside (outside the walls).
  BOOST_TEST(sdf.distance(Vec3(1.65f, 0.3f, 0.0f)) < 0);
  BOOST_TEST(sdf.distance(Vec3(0.8f, 0.3f, 0.8f)) > 0.25f);
}

BOOST_AUTO_TEST_CASE(furniture_glb_matches_brute_force) {
  ImportOptions io;
  io.scale = 0.69f;
  Scene s = loadScene(dataDir() + "/scenes/furniture/kenney/loungeSofa.glb", io);
  SceneSDF sdf = SceneSDF::build(s);
  BOOST_TEST(!sdf.isRoom());
  auto st = compare(s, sdf, 10000, 4, [&](const Eigen::Vector3d& p) {
    double w = winding(s, p);
    if (std::fabs(w - 0.5) < 0.3) return 0;  // not decided by the mesh itself (holes)
    return w > 0.5 ? -1 : 1;
  });
  report("kenney loungeSofa", st, sdf);
  BOOST_TEST(st.skipped < st.n / 50);
}

BOOST_AUTO_TEST_CASE(overlapping_parts_are_inside) {
  std::vector<Vec3> v;
  std::vector<Eigen::Vector3i> f;
  addBox(v, f, Vec3(0, 0, 0), Vec3(0.6f, 0.4f, 0.5f));
  addBox(v, f, Vec3(0.3f, 0.2f, 0.1f), Vec3(0.9f, 0.8f, 0.4f));
  Scene s = makeScene(v, f, "overlap");
  SceneSDF sdf = SceneSDF::build(s);
  BOOST_TEST(sdf.distance(Vec3(0.45f, 0.3f, 0.25f)) < -0.03f);   // in both
  BOOST_TEST(sdf.distance(Vec3(0.1f, 0.1f, 0.25f)) < -0.05f);    // in the first only
  BOOST_TEST(sdf.distance(Vec3(0.8f, 0.6f, 0.25f)) < -0.05f);    // in the second only
  BOOST_TEST(sdf.distance(Vec3(0.1f, 0.7f, 0.25f)) > 0.1f);
}

BOOST_AUTO_TEST_CASE(budget_and_empty_scene_errors) {
  std::vector<Vec3> v;
  std::vector<Eigen::Vector3i> f;
  addBox(v, f, Vec3(0, 0, 0), Vec3(20, 3, 20));
  Scene s = makeScene(v, f, "huge");
  SdfOptions o;
  o.maxBytes = 64u << 20;
  try {
    SceneSDF::build(s, o);
    BOOST_FAIL("expected a budget error");
  } catch (const Error& e) {
    std::string m = e.what();
    BOOST_TEST_MESSAGE(m);
    BOOST_TEST(m.find("huge") == 0);
    BOOST_TEST(m.find("budget") != std::string::npos);
    BOOST_TEST(m.find('\n') == std::string::npos);
  }
  Scene empty;
  empty.source = "empty.obj";
  BOOST_CHECK_THROW(SceneSDF::build(empty), Error);
}

BOOST_AUTO_TEST_CASE(single_thread_path_is_bit_identical) {
  ImportOptions io;
  io.scale = 0.69f;
  Scene s = loadScene(dataDir() + "/scenes/furniture/kenney/bedDouble.glb", io);
  SdfOptions one, two;
  one.threads = 1;
  two.threads = 2;
  SceneSDF a = SceneSDF::build(s, one), b = SceneSDF::build(s, two);
  BOOST_REQUIRE(a.size() == b.size());
  BOOST_TEST(std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0);
}

BOOST_AUTO_TEST_CASE(drake_room_distances_and_room_rule) {
  Scene s = loadScene(dataDir() + "/scenes/rooms/drake_furnished_living_room.glb");
  SceneSDF sdf = SceneSDF::build(s);
  BOOST_TEST(sdf.isRoom());
  BOOST_TEST(std::fabs(sdf.floorY()) < 0.02f);
  // |SDF| against brute-force unsigned distance at random points (sign has no mesh-only truth here).
  Vec3 lo, hi;
  s.bounds(lo, hi);
  // Room semantics: the floor footprint's edge is a wall (windows and doors are openings in the
  // mesh); distances above the floor are capped by the distance to the nearest outside column.
  std::vector<Eigen::Vector2d> outsideCols, insideCols;  // insideCols: footprint columns next to the edge
  for (int k = 0; k < sdf.nz(); ++k)
    for (int i = 0; i < sdf.nx(); ++i) {
      const Eigen::Vector2d c(sdf.origin().x() + (i + 0.5) * sdf.voxel(), sdf.origin().z() + (k + 0.5) * sdf.voxel());
      auto f = [&](int a, int b) { return a < 0 || b < 0 || a >= sdf.nx() || b >= sdf.nz() || sdf.footprint()[size_t(a) + size_t(sdf.nx()) * size_t(b)]; };
      if (!f(i, k)) outsideCols.push_back(c);
      else if (!f(i - 1, k) || !f(i + 1, k) || !f(i, k - 1) || !f(i, k + 1)) insideCols.push_back(c);
    }
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> U(0, 1);
  double maxErr = 0;
  for (int n = 0; n < 1500; ++n) {
    Vec3 p;
    for (int a = 0; a < 3; ++a) p[a] = lo[a] + U(rng) * (hi[a] - lo[a]);
    double truth = bruteUnsigned(s, p.cast<double>());
    if (p.y() >= sdf.floorY()) {
      const int ci = int((p.x() - sdf.origin().x()) / sdf.voxel()), ck = int((p.z() - sdf.origin().z()) / sdf.voxel());
      const bool in = sdf.footprint()[size_t(ci) + size_t(sdf.nx()) * size_t(ck)] != 0;
      for (const auto& c : in ? outsideCols : insideCols)
        truth = std::min(truth, std::max(0.0, (Eigen::Vector2d(p.x(), p.z()) - c).norm() - 0.5 * sdf.voxel()));
    }
    const double err = std::fabs(std::fabs(double(sdf.distance(p))) - truth);
    if (err > sdf.voxel()) BOOST_TEST_MESSAGE("  at " << p.transpose() << " sdf " << sdf.distance(p) << " truth " << truth);
    maxErr = std::max(maxErr, err);
  }
  BOOST_TEST_MESSAGE("drake: max | |sdf| - brute force | over 1500 points " << maxErr * 1000 << " mm, build "
                                                                             << sdf.buildSeconds() << " s");
  BOOST_TEST(maxErr <= sdf.voxel() + 1e-6);
  // Room semantics: free in the middle of the room, solid below the floor, outside the walls and
  // above the ceiling; solid inside the sofa seat, free above it.
  BOOST_TEST(sdf.distance(Vec3(0, 1.0f, 0)) > 0.9f);
  BOOST_TEST(sdf.distance(Vec3(0, -0.05f, 0)) < 0);
  BOOST_TEST(sdf.distance(Vec3(0, 1.0f, 3.1f)) < 0);
  BOOST_TEST(sdf.distance(Vec3(-3.08f, 1.0f, 0)) < 0);
  BOOST_TEST(sdf.distance(Vec3(0, 3.3f, 0)) < 0);
  BOOST_TEST(sdf.distance(Vec3(0, 0.3f, 2.4f)) < 0);
  BOOST_TEST(sdf.distance(Vec3(0, 0.85f, 2.2f)) > 0.1f);
}
