// Filmstrip rasterizer and layout: triangles land on the pixels the camera predicts, the nearer
// surface wins, geometry behind the camera draws nothing, geometry crossing the near plane draws
// only its visible part, wall faces between camera and subject are hidden, and a motion's strip
// has the layout's size, the body in every panel and the same bytes on every run.
#define BOOST_TEST_MODULE filmstrip
#include <boost/test/unit_test.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include <nlohmann/json.hpp>

#include "cli_run.h"
#include "longmotion/filmstrip.h"
#include "longmotion/mannequin.h"

using namespace lm;

namespace {

const Rgb8 kBg = {10, 20, 30};

// 100 × 100, eye on +Z looking at the origin, 90° field of view: focal = 50 px, so a point
// (x, y, 0) at depth 5 lands on pixel (50 + 10 x, 50 − 10 y).
FilmCamera frontCamera() {
  FilmCamera c;
  c.eye = Vec3(0, 0, 5);
  c.target = Vec3(0, 0, 0);
  c.fovYDeg = 90;
  return c;
}

struct Mesh {
  Points v;
  Faces f;
  FilmMesh film(const Rgb8& colour) const {
    FilmMesh m;
    m.vertices = &v;
    m.faces = &f;
    m.colour = colour;
    return m;
  }
};

// Square [x0, x1] × [y0, y1] in the plane z (two triangles).
Mesh square(float x0, float x1, float y0, float y1, float z) {
  Mesh m;
  m.v.resize(4, 3);
  m.v << x0, y0, z, x1, y0, z, x1, y1, z, x0, y1, z;
  m.f.resize(2, 3);
  m.f << 0, 1, 2, 0, 2, 3;
  return m;
}

const std::uint8_t* px(const RgbImage& img, int x, int y) { return &img.rgb[(size_t(y) * size_t(img.width) + size_t(x)) * 3]; }
bool isBg(const RgbImage& img, int x, int y) {
  const std::uint8_t* p = px(img, x, y);
  return p[0] == kBg[0] && p[1] == kBg[1] && p[2] == kBg[2];
}
int drawnPixels(const FilmCanvas& c, int y0, int y1) {
  int n = 0;
  for (int y = y0; y < y1; ++y)
    for (int x = 0; x < c.image.width; ++x) n += !isBg(c.image, x, y);
  return n;
}
// red-dominant = the shaded colour {255, 0, 0}; blue-dominant = {0, 0, 255}
bool reddish(const RgbImage& img, int x, int y) { return px(img, x, y)[0] > 60 && px(img, x, y)[2] == 0; }
bool bluish(const RgbImage& img, int x, int y) { return px(img, x, y)[2] > 60 && px(img, x, y)[0] == 0; }

// Orange body pixels (236, 122, 34 shaded): red well above green, green well above blue.
bool bodyPixel(const std::uint8_t* p) { return p[0] > 70 && p[0] > p[1] + 40 && p[1] > p[2] + 25; }

Motion walkMotion(int frames) {
  Motion m;
  m.fps = 30;
  for (int i = 0; i < frames; ++i) {
    BodyParams p;
    p.t = Vec3(0.04f * float(i), 0, 0);  // 1.2 m/s along +X
    m.frames.push_back(p);
  }
  return m;
}

const BodyModel& mannequin() {
  static const BodyModel b = buildMannequin();
  return b;
}

}  // namespace

BOOST_AUTO_TEST_CASE(triangle_lands_where_the_camera_projects_it) {
  FilmCanvas c = makeFilmCanvas(100, 100, kBg);
  const Mesh sq = square(-1, 1, -1, 1, 0);  // pixels 40..60 both ways
  drawFilmMesh(c, frontCamera(), sq.film({255, 0, 0}));
  BOOST_TEST(reddish(c.image, 50, 50));
  BOOST_TEST(reddish(c.image, 41, 41));
  BOOST_TEST(reddish(c.image, 58, 58));
  BOOST_TEST(isBg(c.image, 38, 50));
  BOOST_TEST(isBg(c.image, 61, 50));
  BOOST_TEST(isBg(c.image, 50, 38));
  BOOST_TEST(isBg(c.image, 50, 61));
  BOOST_TEST(c.depth[50 * 100 + 50] == 0.2f, boost::test_tools::tolerance(1e-5f));  // 1 / 5 m
  BOOST_TEST(c.depth[10 * 100 + 10] == 0.0f);
  // only the 20 × 20 square is covered (pixel centres 40.5 .. 59.5)
  BOOST_TEST(drawnPixels(c, 0, 100) == 400);

  // off-centre: a small square at x ∈ [2, 3], y ∈ [−3, −2] → pixels x 70..80, y 70..80
  FilmCanvas d = makeFilmCanvas(100, 100, kBg);
  const Mesh off = square(2, 3, -3, -2, 0);
  drawFilmMesh(d, frontCamera(), off.film({255, 0, 0}));
  BOOST_TEST(reddish(d.image, 75, 75));
  BOOST_TEST(isBg(d.image, 25, 25));
  BOOST_TEST(drawnPixels(d, 0, 100) == 100);
}

BOOST_AUTO_TEST_CASE(nearer_surface_wins_in_either_order) {
  const Mesh farRed = square(-2, 2, -2, 2, 0);     // depth 5
  const Mesh nearBlue = square(-1, 1, -1, 1, 2);   // depth 3
  for (int order = 0; order < 2; ++order) {
    FilmCanvas c = makeFilmCanvas(100, 100, kBg);
    if (order == 0) {
      drawFilmMesh(c, frontCamera(), farRed.film({255, 0, 0}));
      drawFilmMesh(c, frontCamera(), nearBlue.film({0, 0, 255}));
    } else {
      drawFilmMesh(c, frontCamera(), nearBlue.film({0, 0, 255}));
      drawFilmMesh(c, frontCamera(), farRed.film({255, 0, 0}));
    }
    BOOST_TEST(bluish(c.image, 50, 50), "order " << order);
    BOOST_TEST(reddish(c.image, 31, 50), "order " << order);  // red rim outside the blue square
    BOOST_TEST(c.depth[50 * 100 + 50] == 1.0f / 3.0f, boost::test_tools::tolerance(1e-5f));
  }
}

BOOST_AUTO_TEST_CASE(depth_is_interpolated_perspective_correctly) {
  // a plane tilted in depth: z from −5 (left, depth 10) to +3 (right, depth 2); the depth at each
  // pixel must match the ray–plane intersection, which linear screen-space depth would not
  Mesh m;
  m.v.resize(3, 3);
  m.v << -4, -4, -5, 4, -4, 3, 0, 4, -1;
  m.f.resize(1, 3);
  m.f << 0, 1, 2;
  FilmCanvas c = makeFilmCanvas(100, 100, kBg);
  drawFilmMesh(c, frontCamera(), m.film({255, 0, 0}));
  int checked = 0;
  for (int x = 0; x < 100; ++x) {
    const float d = c.depth[50 * 100 + size_t(x)];
    if (d == 0) continue;
    // ray through pixel x at row 50: direction ((x + 0.5 − 50)/50, 0, −1); plane z = −1 + x_world
    // (through the three vertices: z = x − 1 at y = 0 ... checked by the vertices above)
    const float u = (float(x) + 0.5f - 50.0f) / 50.0f;  // x_world = u · depth
    // z_world = 5 − depth and z_world = x_world − 1  →  depth = 6 / (1 + u)
    const float expect = (1.0f + u) / 6.0f;
    BOOST_TEST(d == expect, boost::test_tools::tolerance(1e-3f));
    ++checked;
  }
  BOOST_TEST(checked > 20);
}

BOOST_AUTO_TEST_CASE(behind_the_camera_draws_nothing) {
  FilmCanvas c = makeFilmCanvas(100, 100, kBg);
  const Mesh behind = square(-1, 1, -1, 1, 10);  // the eye is at z = 5 looking towards −Z
  drawFilmMesh(c, frontCamera(), behind.film({255, 0, 0}));
  BOOST_TEST(drawnPixels(c, 0, 100) == 0);
  BOOST_TEST(std::count(c.depth.begin(), c.depth.end(), 0.0f) == 100 * 100);
}

BOOST_AUTO_TEST_CASE(crossing_the_near_plane_draws_only_the_visible_part) {
  // a floor strip 0.5 m below the eye from far in front to far behind the camera: every visible
  // point is below the horizon, so nothing may land in the top half (a vertex behind the camera
  // projected without clipping would flip there)
  Mesh floor;
  floor.v.resize(4, 3);
  floor.v << -1, -0.5f, -20, 1, -0.5f, -20, 1, -0.5f, 30, -1, -0.5f, 30;
  floor.f.resize(2, 3);
  floor.f << 0, 1, 2, 0, 2, 3;
  FilmCanvas c = makeFilmCanvas(100, 100, kBg);
  drawFilmMesh(c, frontCamera(), floor.film({255, 0, 0}));
  BOOST_TEST(drawnPixels(c, 0, 50) == 0);
  BOOST_TEST(drawnPixels(c, 50, 100) > 300);
  BOOST_TEST(reddish(c.image, 50, 99));  // right below the eye, near the near plane
  // and a single triangle with one vertex behind the eye
  Mesh tri;
  tri.v.resize(3, 3);
  tri.v << -1, -1, 0, 1, -1, 0, 0, -1, 8;
  tri.f.resize(1, 3);
  tri.f << 0, 1, 2;
  FilmCanvas d = makeFilmCanvas(100, 100, kBg);
  drawFilmMesh(d, frontCamera(), tri.film({255, 0, 0}));
  BOOST_TEST(drawnPixels(d, 0, 60) == 0);  // the square's bottom edge (y = −1 at depth 5) is row 60
  BOOST_TEST(drawnPixels(d, 60, 100) > 200);
}

BOOST_AUTO_TEST_CASE(cut_depth_and_same_side_rule_hide_occluders) {
  const Mesh wallNear = square(-2, 2, -2, 2, 2);   // depth 3, between the camera and the subject
  const Mesh wallFar = square(-2, 2, -2, 2, -3);   // depth 8, behind the subject
  const Vec3 subject(0, 0, 0);
  FilmCanvas c = makeFilmCanvas(100, 100, kBg);
  FilmMesh a = wallNear.film({255, 0, 0});
  a.sameSideAs = &subject;
  drawFilmMesh(c, frontCamera(), a);
  BOOST_TEST(drawnPixels(c, 0, 100) == 0);
  FilmMesh b = wallFar.film({0, 0, 255});
  b.sameSideAs = &subject;
  drawFilmMesh(c, frontCamera(), b);
  BOOST_TEST(bluish(c.image, 50, 50));
  // cut depth: the near square is clipped away entirely when the cut lies behind it
  FilmCanvas d = makeFilmCanvas(100, 100, kBg);
  FilmMesh e = wallNear.film({255, 0, 0});
  e.cutDepthM = 4;
  drawFilmMesh(d, frontCamera(), e);
  BOOST_TEST(drawnPixels(d, 0, 100) == 0);
  e.cutDepthM = 2;
  drawFilmMesh(d, frontCamera(), e);
  BOOST_TEST(reddish(d.image, 50, 50));
}

BOOST_AUTO_TEST_CASE(back_face_culling_keeps_the_picture_of_a_closed_mesh) {
  // a box wound counter-clockwise from outside (appendBoxMesh), seen from a corner direction
  std::vector<Vec3> v;
  std::vector<Eigen::Vector3i> f;
  appendBoxMesh(Vec3(-1, -1, -1), Vec3(1, 1, 1), v, f);
  Mesh box;
  box.v.resize(Eigen::Index(v.size()), 3);
  for (size_t i = 0; i < v.size(); ++i) box.v.row(Eigen::Index(i)) = v[i].transpose();
  box.f.resize(Eigen::Index(f.size()), 3);
  for (size_t i = 0; i < f.size(); ++i) box.f.row(Eigen::Index(i)) = f[i].transpose();
  FilmCamera cam = frontCamera();
  cam.eye = Vec3(3, 2.5f, 4);
  FilmCanvas both = makeFilmCanvas(100, 100, kBg), culled = makeFilmCanvas(100, 100, kBg);
  drawFilmMesh(both, cam, box.film({255, 0, 0}));
  FilmMesh m = box.film({255, 0, 0});
  m.cullBackFaces = true;
  drawFilmMesh(culled, cam, m);
  BOOST_TEST(drawnPixels(both, 0, 100) > 500);
  BOOST_TEST((culled.image.rgb == both.image.rgb));
  BOOST_TEST((culled.depth == both.depth));
  // seen from inside, every face is a back face
  FilmCamera inside = cam;
  inside.eye = Vec3(0.2f, 0.1f, 0.5f);
  FilmCanvas in = makeFilmCanvas(100, 100, kBg);
  drawFilmMesh(in, inside, m);
  BOOST_TEST(drawnPixels(in, 0, 100) == 0);
}

BOOST_AUTO_TEST_CASE(bad_meshes_are_errors) {
  FilmCanvas c = makeFilmCanvas(10, 10, kBg);
  Mesh m = square(-1, 1, -1, 1, 0);
  m.f(1, 2) = 7;
  BOOST_CHECK_THROW(drawFilmMesh(c, frontCamera(), m.film({1, 2, 3})), Error);
  FilmCamera up;
  up.eye = Vec3(0, 5, 0);
  up.target = Vec3(0, 0, 0);
  const Mesh ok = square(-1, 1, -1, 1, 0);
  BOOST_CHECK_THROW(drawFilmMesh(c, up, ok.film({1, 2, 3})), Error);
  BOOST_CHECK_THROW(makeFilmCanvas(0, 10, kBg), Error);
}

BOOST_AUTO_TEST_CASE(panel_frames_are_evenly_spaced_with_first_and_last) {
  BOOST_TEST(filmstripFrames(117, 8) == (std::vector<int>{0, 17, 33, 50, 66, 83, 99, 116}), boost::test_tools::per_element());
  BOOST_TEST(filmstripFrames(3, 8) == (std::vector<int>{0, 1, 2}), boost::test_tools::per_element());
  BOOST_TEST(filmstripFrames(50, 1) == (std::vector<int>{0}), boost::test_tools::per_element());
  BOOST_TEST(filmstripFrames(2, 2) == (std::vector<int>{0, 1}), boost::test_tools::per_element());
  BOOST_CHECK_THROW(filmstripFrames(0, 8), Error);
  BOOST_CHECK_THROW(filmstripFrames(10, 0), Error);
}

BOOST_AUTO_TEST_CASE(text_uses_the_built_in_font) {
  RgbImage img(60, 20, 255, 255, 255);
  drawFilmText(img, 1, 1, "1.3 s", 1, {0, 0, 0});
  int dark = 0;
  for (size_t i = 0; i < img.rgb.size(); i += 3) dark += img.rgb[i] == 0;
  // '1' 10 + '.' 4 + '3' 14 + 's' 12 lit cells of the 5×7 glyphs
  BOOST_TEST(dark == 40);
  // '1' at columns 1..5: its stem is the middle column, rows 1..7
  for (int y = 1; y <= 7; ++y) BOOST_TEST(img.rgb[(size_t(y) * 60 + 3) * 3] == 0);
}

BOOST_AUTO_TEST_CASE(strip_layout_body_in_every_panel_and_deterministic) {
  const BodyModel& body = mannequin();
  const Motion m = walkMotion(61);
  FilmstripOptions o;
  o.panels = 5;
  o.columns = 2;
  o.panelWidth = 96;
  o.panelHeight = 120;
  const RgbImage img = renderFilmstrip(body, m, nullptr, o);
  BOOST_TEST(img.width == 2 * 96);
  BOOST_TEST(img.height == 3 * 120);
  for (int i = 0; i < 5; ++i) {
    const int ox = (i % 2) * 96, oy = (i / 2) * 120;
    int bodyPx = 0;
    for (int y = oy + 30; y < oy + 90; ++y)  // the central half of the panel
      for (int x = ox + 24; x < ox + 72; ++x) bodyPx += bodyPixel(px(img, x, y));
    BOOST_TEST(bodyPx > 500, "panel " << i << ": " << bodyPx << " body pixels near the centre");
  }
  // the unused sixth cell stays background: no body there
  int sixth = 0;
  for (int y = 240; y < 360; ++y)
    for (int x = 96; x < 192; ++x) sixth += bodyPixel(px(img, x, y));
  BOOST_TEST(sixth == 0);
  const RgbImage again = renderFilmstrip(body, m, nullptr, o);
  BOOST_TEST((again.rgb == img.rgb));
  // one row by default; panels beyond the motion's frames are dropped
  FilmstripOptions one;
  one.panelWidth = 40;
  one.panelHeight = 50;
  one.supersample = 1;
  BOOST_TEST(renderFilmstrip(body, walkMotion(3), nullptr, one).width == 3 * 40);
  BOOST_TEST(renderFilmstrip(body, walkMotion(30), nullptr, one).width == 8 * 40);
  BOOST_TEST(renderFilmstrip(body, walkMotion(30), nullptr, one).height == 50);
}

BOOST_AUTO_TEST_CASE(scene_floor_is_a_checkerboard_and_furniture_is_drawn) {
  const BodyModel& body = mannequin();
  // a 6 m floor and a box beyond the walk (the camera is on the −Z side)
  std::vector<Vec3> v = {Vec3(-3, 0, -3), Vec3(-3, 0, 3), Vec3(3, 0, 3), Vec3(3, 0, -3)};
  std::vector<Eigen::Vector3i> f = {Eigen::Vector3i(0, 1, 2), Eigen::Vector3i(0, 2, 3)};
  appendBoxMesh(Vec3(0.6f, 0, 0.6f), Vec3(1.2f, 0.5f, 1.2f), v, f);
  Scene s;
  s.vertices.resize(Eigen::Index(v.size()), 3);
  for (size_t i = 0; i < v.size(); ++i) s.vertices.row(Eigen::Index(i)) = v[i].transpose();
  s.faces.resize(Eigen::Index(f.size()), 3);
  for (size_t i = 0; i < f.size(); ++i) s.faces.row(Eigen::Index(i)) = f[i].transpose();
  s.faceObject.assign(f.size(), 0);
  s.objects.resize(1);
  s.objects[0].triangleCount = int(f.size());
  const Motion m = walkMotion(31);
  FilmstripOptions o;
  o.panels = 2;
  o.panelWidth = 160;
  o.panelHeight = 200;
  const RgbImage img = renderFilmstrip(body, m, &s, o);
  BOOST_TEST(img.width == 320);
  // the floor shows two square tones: count distinct grey levels in the bottom rows, away from the body
  int light = 0, dark = 0;
  for (int y = 185; y < 198; ++y)
    for (int x = 2; x < 40; ++x) {
      const std::uint8_t* p = px(img, x, y);
      if (bodyPixel(p)) continue;
      if (p[0] > 200) ++light;
      else if (p[0] > 150) ++dark;
    }
  BOOST_TEST(light > 50);
  BOOST_TEST(dark > 50);
  // the strip differs from the floor-only one (the box is drawn)
  BOOST_TEST((img.rgb != renderFilmstrip(body, m, nullptr, o).rgb));
  Motion empty;
  BOOST_CHECK_THROW(renderFilmstrip(body, empty, &s, o), Error);
  FilmstripOptions bad = o;
  bad.panels = 0;
  BOOST_CHECK_THROW(renderFilmstrip(body, m, &s, bad), Error);
}

BOOST_AUTO_TEST_CASE(cli_synthesize_writes_the_filmstrip) {
  // the linear-interpolation baseline without optimization: the fastest synthesis
  ::setenv("LONGMOTION_MODELS", (std::string(LM_SOURCE_DIR) + "/models").c_str(), 0);
  const std::string out = std::string(LM_BINARY_DIR) + "/test_filmstrip_cli.png";
  std::remove(out.c_str());
  const clirun::Result r = clirun::run("synthesize --room 7 --start 0.5,4.63 --end 1.3,4.0 --interp --no-optimize --candidates 1 --json"
                                       " --out " + std::string(LM_BINARY_DIR) + "/test_filmstrip_cli.glb --film " + out + " --film-frames 4",
                                       "test_filmstrip_cli");
  BOOST_REQUIRE_MESSAGE(r.code == 0, r.err);
  const nlohmann::json j = nlohmann::json::parse(r.out);
  BOOST_TEST(j["files"]["film"].get<std::string>() == out);
  const std::string png = clirun::slurp(out);
  BOOST_REQUIRE(png.size() > 24);
  BOOST_TEST(png.compare(1, 3, "PNG") == 0);
  auto be32 = [&](size_t p) {
    return uint32_t((unsigned char)png[p]) << 24 | uint32_t((unsigned char)png[p + 1]) << 16 |
           uint32_t((unsigned char)png[p + 2]) << 8 | uint32_t((unsigned char)png[p + 3]);
  };
  BOOST_TEST(be32(16) == 4u * 320u);  // IHDR width, height: 4 panels of 320 × 400 in one row
  BOOST_TEST(be32(20) == 400u);
  const clirun::Result bad = clirun::run("synthesize --room 7 --start 0.5,4.63 --end 1.3,4.0 --film x.png --film-frames 0",
                                         "test_filmstrip_cli_bad");
  BOOST_TEST(bad.code == 2);
  BOOST_TEST(bad.err.find("--film-frames") != std::string::npos, bad.err);
}
