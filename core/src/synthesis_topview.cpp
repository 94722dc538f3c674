// Top view of a synthesis result. Contract in synthesizer.h.
#include <cmath>

#include "longmotion/scene_topview.h"
#include "longmotion/synthesizer.h"

namespace lm {

namespace {
void line(RgbImage& im, float x0, float y0, float x1, float y1, int w, std::uint8_t r, std::uint8_t g, std::uint8_t b) {
  const int n = std::max(1, int(std::ceil(std::max(std::abs(x1 - x0), std::abs(y1 - y0)))));
  for (int i = 0; i <= n; ++i) {
    const float u = float(i) / n;
    const int cx = int(std::lround(x0 + u * (x1 - x0))), cy = int(std::lround(y0 + u * (y1 - y0)));
    for (int dy = -w; dy <= w; ++dy)
      for (int dx = -w; dx <= w; ++dx) im.set(cx + dx, cy + dy, r, g, b);
  }
}
void dot(RgbImage& im, float x, float y, int rad, std::uint8_t r, std::uint8_t g, std::uint8_t b) {
  for (int dy = -rad; dy <= rad; ++dy)
    for (int dx = -rad; dx <= rad; ++dx)
      if (dx * dx + dy * dy <= rad * rad) im.set(int(std::lround(x)) + dx, int(std::lround(y)) + dy, r, g, b);
}
}  // namespace

RgbImage renderSynthesisTopView(const PreparedScene& ps, const SynthesisResult& res, float ppm) {
  RgbImage im = renderTopView(ps.scene, ps.sdf, ps.walk, ppm);
  const float x0 = ps.sdf.origin().x(), z0 = ps.sdf.origin().z();
  auto px = [&](float x) { return (x - x0) * ppm; };
  auto pz = [&](float z) { return (z - z0) * ppm; };
  for (size_t i = 0; i + 1 < res.path.points.size(); ++i)
    line(im, px(res.path.points[i].x()), pz(res.path.points[i].y()), px(res.path.points[i + 1].x()), pz(res.path.points[i + 1].y()), 1,
         40, 90, 220);
  const auto& fr = res.motion.frames;
  if (!fr.empty() && !res.path.points.empty()) {
    const Eigen::Vector2f off = res.path.points.front() - Eigen::Vector2f(fr.front().t.x(), fr.front().t.z());
    for (size_t i = 0; i + 1 < fr.size(); ++i)
      line(im, px(fr[i].t.x() + off.x()), pz(fr[i].t.z() + off.y()), px(fr[i + 1].t.x() + off.x()), pz(fr[i + 1].t.z() + off.y()), 0, 220,
           30, 30);
    for (int f : res.subgoalFrames) dot(im, px(fr[size_t(f)].t.x() + off.x()), pz(fr[size_t(f)].t.z() + off.y()), 3, 0, 0, 0);
    dot(im, px(res.path.points.front().x()), pz(res.path.points.front().y()), 5, 30, 170, 30);
    const Eigen::Vector2f e = res.sit ? res.sit->seated : res.path.points.back();
    dot(im, px(e.x()), pz(e.y()), 5, 200, 30, 200);
  }
  return im;
}

}  // namespace lm
