// ContactIndex vs brute force; point crops (canonical frame, fixed count, determinism).
#define BOOST_TEST_MODULE contact_index
#include <boost/test/unit_test.hpp>

#include <cmath>
#include <cstdlib>
#include <random>

#include "longmotion/contact_index.h"
#include "longmotion/scene.h"
#include "longmotion/scene_crops.h"
#include "longmotion/scene_sdf.h"

using namespace lm;

namespace {
std::string dataDir() {
  const char* e = std::getenv("LONGMOTION_DATA");
  return e && *e ? std::string(e) : std::string(LM_SOURCE_DIR) + "/../shared/data";
}
Scene furniture() {
  ImportOptions io;
  io.scale = 0.69f;
  return loadScene(dataDir() + "/scenes/furniture/kenney/chairCushion.glb", io);
}
double surfaceArea(const Scene& s) {
  double a = 0;
  for (Eigen::Index f = 0; f < s.faces.rows(); ++f) {
    Vec3 p0 = s.vertices.row(s.faces(f, 0)), p1 = s.vertices.row(s.faces(f, 1)), p2 = s.vertices.row(s.faces(f, 2));
    a += 0.5 * double((p1 - p0).cross(p2 - p0).norm());
  }
  return a;
}
}  // namespace

BOOST_AUTO_TEST_CASE(samples_are_area_uniform_and_on_the_surface) {
  Scene s = furniture();
  ContactIndex ci = ContactIndex::build(s);
  const double expected = surfaceArea(s) / (0.01 * 0.01);
  BOOST_TEST_MESSAGE("samples " << ci.samples() << " expected " << expected);
  BOOST_TEST(std::fabs(ci.samples() - expected) < 0.03 * expected + 10);
  for (int i = 0; i < ci.samples(); i += 97) {
    const int f = ci.sampleTriangle()[size_t(i)];
    float d = pointTriangleDistance(ci.points().row(i).transpose(), s.vertices.row(s.faces(f, 0)).transpose(),
                                    s.vertices.row(s.faces(f, 1)).transpose(), s.vertices.row(s.faces(f, 2)).transpose());
    BOOST_TEST(d < 1e-5f);
  }
  // Deterministic per seed.
  ContactIndex again = ContactIndex::build(s);
  BOOST_TEST((again.points() - ci.points()).cwiseAbs().maxCoeff() == 0.0f);
  ContactOptions o;
  o.seed = 2;
  ContactIndex other = ContactIndex::build(s, o);
  BOOST_TEST((other.points().rows() != ci.points().rows() ||
              (other.points() - ci.points()).cwiseAbs().maxCoeff() > 0.0f));
}

BOOST_AUTO_TEST_CASE(nearest_matches_brute_force) {
  Scene s = furniture();
  ContactIndex ci = ContactIndex::build(s);
  Vec3 lo, hi;
  s.bounds(lo, hi);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> U(0, 1);
  int mismatches = 0;
  double maxSurfErr = 0;
  for (int q = 0; q < 2000; ++q) {
    Vec3 p;
    for (int a = 0; a < 3; ++a) p[a] = lo[a] - 0.2f + U(rng) * (hi[a] - lo[a] + 0.4f);
    // Brute force over samples.
    float best = 1e30f;
    for (int i = 0; i < ci.samples(); ++i) best = std::min(best, (ci.points().row(i).transpose() - p).squaredNorm());
    ContactHit h = ci.nearest(p);
    if (std::fabs(h.distance - std::sqrt(best)) > 1e-6f) ++mismatches;
    BOOST_TEST((h.point - p).norm() == h.distance, boost::test_tools::tolerance(1e-5f));
    // Exact surface distance by brute force over triangles.
    float exact = 1e30f;
    for (Eigen::Index f = 0; f < s.faces.rows(); ++f)
      exact = std::min(exact, pointTriangleDistance(p, s.vertices.row(s.faces(f, 0)).transpose(),
                                                    s.vertices.row(s.faces(f, 1)).transpose(),
                                                    s.vertices.row(s.faces(f, 2)).transpose()));
    ContactHit hs = ci.nearestSurface(p);
    BOOST_TEST(hs.distance >= exact - 1e-5f);
    BOOST_TEST(hs.distance <= h.distance + 1e-6f);
    maxSurfErr = std::max(maxSurfErr, double(hs.distance - exact));
    BOOST_TEST(h.distance - exact < 0.02f);  // samples are ~1 cm apart
  }
  BOOST_TEST_MESSAGE("nearestSurface max excess over exact: " << maxSurfErr * 1000 << " mm");
  BOOST_TEST(mismatches == 0);
  BOOST_TEST(maxSurfErr < 0.01);
}

BOOST_AUTO_TEST_CASE(errors) {
  Scene empty;
  empty.source = "empty.ply";
  BOOST_CHECK_THROW(ContactIndex::build(empty), Error);
  Scene s = furniture();
  ContactOptions o;
  o.maxSamples = 100;
  try {
    ContactIndex::build(s, o);
    BOOST_ERROR("expected budget error");
  } catch (const Error& e) {
    BOOST_TEST(std::string(e.what()).find("budget") != std::string::npos);
  }
}

BOOST_AUTO_TEST_CASE(canonical_frame) {
  const Vec3 o(1, 0, 2);
  // Heading 90° faces +X: a point 1 m along +X from the origin is 1 m ahead (+Z canonical).
  Vec3 c = toCanonical(Vec3(2, 0.5f, 2), o, 90);
  BOOST_TEST((c - Vec3(0, 0.5f, 1)).norm() < 1e-6f);
  Vec3 back = fromCanonical(c, o, 90);
  BOOST_TEST((back - Vec3(2, 0.5f, 2)).norm() < 1e-6f);
  // Heading 0: identity up to translation; left of the body (+X when facing +Z) stays +X.
  BOOST_TEST((toCanonical(Vec3(1.5f, 0, 2), o, 0) - Vec3(0.5f, 0, 0)).norm() < 1e-6f);
}

BOOST_AUTO_TEST_CASE(crops_fixed_count_in_box_deterministic) {
  Scene s = loadScene(dataDir() + "/scenes/rooms/kenney_bedroom_6x4m.glb");
  ContactOptions co;
  co.spacing = 0.02f;
  ContactIndex ci = ContactIndex::build(s, co);
  CropSpec spec = cropForSegment(Vec3(3.0f, 0, 2.0f), 90.0f, Vec3(4.2f, 0, 2.9f), 1.0f, 2048);
  CropWorkspace ws;
  Points a, b, c;
  const int n = cropPoints(ci, spec, 11, ws, a);
  BOOST_TEST(n > 2048);
  BOOST_TEST(a.rows() == 2048);
  for (int i = 0; i < a.rows(); ++i) {
    BOOST_TEST(((a.row(i).transpose().array() >= spec.boxMin.array() - 1e-5f).all()));
    BOOST_TEST(((a.row(i).transpose().array() <= spec.boxMax.array() + 1e-5f).all()));
  }
  cropPoints(ci, spec, 11, ws, b);
  BOOST_TEST((a - b).cwiseAbs().maxCoeff() == 0.0f);
  cropPoints(ci, spec, 12, ws, c);
  BOOST_TEST((a - c).cwiseAbs().maxCoeff() > 0.0f);
  // Points map back to scene samples.
  for (int i = 0; i < 50; ++i) {
    Vec3 w = fromCanonical(a.row(i).transpose(), spec.origin, spec.headingDeg);
    BOOST_TEST(ci.nearest(w).distance < 1e-4f);
  }
  // A box with few samples repeats them; an empty box gives zeros.
  CropSpec tiny = spec;
  tiny.boxMin = Vec3(-0.05f, -0.05f, -0.05f);
  tiny.boxMax = Vec3(0.05f, 0.02f, 0.05f);
  const int m = cropPoints(ci, tiny, 3, ws, a);
  BOOST_TEST(m > 0);
  BOOST_TEST(m < 2048);
  BOOST_TEST(a.rows() == 2048);
  CropSpec none = spec;
  none.boxMin = Vec3(0, 10, 0);
  none.boxMax = Vec3(0.1f, 10.1f, 0.1f);
  BOOST_TEST(cropPoints(ci, none, 3, ws, a) == 0);
  BOOST_TEST(a.cwiseAbs().maxCoeff() == 0.0f);
}

BOOST_AUTO_TEST_CASE(two_thread_tree_build_is_identical) {
  // The root split is made first, its two subtrees built concurrently: same tree, same answers.
  Scene s = loadScene(dataDir() + "/scenes/rooms/kenney_bedroom_6x4m.glb");
  ContactOptions one, two;
  one.threads = 1;
  two.threads = 2;
  ContactIndex a = ContactIndex::build(s, one), b = ContactIndex::build(s, two);
  BOOST_REQUIRE(a.samples() == b.samples());
  BOOST_TEST((a.points() - b.points()).cwiseAbs().maxCoeff() == 0.0f);
  Vec3 lo, hi;
  s.bounds(lo, hi);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> U(0, 1);
  std::vector<std::pair<std::uint32_t, float>> ra, rb;
  int differ = 0, brute = 0;
  for (int q = 0; q < 3000; ++q) {
    Vec3 p;
    for (int k = 0; k < 3; ++k) p[k] = lo[k] - 0.2f + U(rng) * (hi[k] - lo[k] + 0.4f);
    const ContactHit ha = a.nearest(p), hb = b.nearest(p);
    if (ha.sample != hb.sample || ha.distance != hb.distance) ++differ;
    if (q % 100 == 0) {
      float best = 1e30f;
      for (int i = 0; i < b.samples(); ++i) best = std::min(best, (b.points().row(i).transpose() - p).squaredNorm());
      if (std::fabs(hb.distance - std::sqrt(best)) > 1e-6f) ++brute;
    }
    a.radius(p, 0.05f, ra);
    b.radius(p, 0.05f, rb);
    if (ra != rb) ++differ;
  }
  BOOST_TEST(differ == 0);
  BOOST_TEST(brute == 0);
}
