// Top-view floor plan rendering (see scene_topview.h).
#include "longmotion/scene_topview.h"

#include <algorithm>
#include <cmath>

namespace lm {

namespace {
struct Col { int r, g, b; };
Col categoryColour(const std::string& c) {
  if (c == "chair" || c == "sofa" || c == "bench" || c == "stool" || c == "ottoman" || c == "toilet") return {235, 150, 55};
  if (c == "bed") return {95, 135, 225};
  if (c == "table" || c == "coffee_table") return {165, 115, 70};
  if (c == "cabinet" || c == "bookcase") return {150, 120, 175};
  if (c == "curtain") return {205, 175, 205};
  return {150, 150, 150};
}
bool isShell(const std::string& c) {
  return c == "floor" || c == "wall" || c == "room" || c == "ceiling" || c == "door" || c == "window" || c == "lamp";
}
}  // namespace

RgbImage renderTopView(const Scene& scene, const SceneSDF& sdf, const WalkableMap& walk, float ppm) {
  const float x0 = sdf.origin().x(), z0 = sdf.origin().z();
  const float ex = sdf.voxel() * float(sdf.nx()), ez = sdf.voxel() * float(sdf.nz());
  const int W = std::max(1, int(std::ceil(ex * ppm))), H = std::max(1, int(std::ceil(ez * ppm)));
  RgbImage im(W, H, 30, 30, 36);
  const auto& foot = sdf.footprint();
  const float y1 = sdf.floorY() + 1.0f;
  for (int py = 0; py < H; ++py)
    for (int px = 0; px < W; ++px) {
      const float x = x0 + (float(px) + 0.5f) / ppm, z = z0 + (float(py) + 0.5f) / ppm;
      if (!foot.empty()) {
        const int vi = std::clamp(int((x - x0) / sdf.voxel()), 0, sdf.nx() - 1);
        const int vk = std::clamp(int((z - z0) / sdf.voxel()), 0, sdf.nz() - 1);
        if (!foot[size_t(vi) + size_t(sdf.nx()) * size_t(vk)]) continue;
      }
      if (sdf.distance(Vec3(x, y1, z)) < 0) { im.set(px, py, 85, 85, 95); continue; }
      const int c = walk.componentAt(x, z);
      if (c == 0) im.set(px, py, 185, 228, 185);
      else if (c > 0) im.set(px, py, 232, 228, 150);
      else im.set(px, py, 240, 238, 232);
    }
  // Furniture footprints: projected triangles, blended.
  for (const auto& o : scene.objects) {
    if (isShell(o.category)) continue;
    const Col col = categoryColour(o.category);
    std::vector<unsigned char> mask(size_t(W) * size_t(H), 0);
    for (int f = o.firstTriangle; f < o.firstTriangle + o.triangleCount; ++f) {
      float X[3], Z[3];
      for (int c = 0; c < 3; ++c) {
        X[c] = (scene.vertices(scene.faces(f, c), 0) - x0) * ppm;
        Z[c] = (scene.vertices(scene.faces(f, c), 2) - z0) * ppm;
      }
      const int a0 = std::max(0, int(std::floor(std::min({X[0], X[1], X[2]})))), a1 = std::min(W - 1, int(std::ceil(std::max({X[0], X[1], X[2]}))));
      const int b0 = std::max(0, int(std::floor(std::min({Z[0], Z[1], Z[2]})))), b1 = std::min(H - 1, int(std::ceil(std::max({Z[0], Z[1], Z[2]}))));
      for (int b = b0; b <= b1; ++b)
        for (int a = a0; a <= a1; ++a) {
          const float px = float(a) + 0.5f, pz = float(b) + 0.5f;
          float e[3];
          for (int q = 0; q < 3; ++q) {
            const int r = (q + 1) % 3;
            e[q] = (X[r] - X[q]) * (pz - Z[q]) - (Z[r] - Z[q]) * (px - X[q]);
          }
          if ((e[0] >= 0 && e[1] >= 0 && e[2] >= 0) || (e[0] <= 0 && e[1] <= 0 && e[2] <= 0)) mask[size_t(a) + size_t(W) * size_t(b)] = 1;
        }
    }
    for (int b = 0; b < H; ++b)
      for (int a = 0; a < W; ++a) {
        const size_t i = size_t(a) + size_t(W) * size_t(b);
        if (!mask[i]) continue;
        // Outline: darker where a neighbour is outside the mask.
        bool edge = a == 0 || b == 0 || a == W - 1 || b == H - 1 || !mask[i - 1] || !mask[i + 1] || !mask[i - size_t(W)] || !mask[i + size_t(W)];
        std::uint8_t* p = &im.rgb[i * 3];
        const float t = edge ? 1.0f : 0.8f;
        const float k = edge ? 0.6f : 1.0f;
        p[0] = std::uint8_t(float(p[0]) * (1 - t) + float(col.r) * k * t);
        p[1] = std::uint8_t(float(p[1]) * (1 - t) + float(col.g) * k * t);
        p[2] = std::uint8_t(float(p[2]) * (1 - t) + float(col.b) * k * t);
      }
  }
  auto toPx = [&](float x, float z, float& a, float& b) { a = (x - x0) * ppm; b = (z - z0) * ppm; };
  auto line = [&](float xa, float za, float xb, float zb, int r, int g, int bl) {
    float a0, b0, a1, b1;
    toPx(xa, za, a0, b0);
    toPx(xb, zb, a1, b1);
    const int n = int(std::max(std::fabs(a1 - a0), std::fabs(b1 - b0))) + 1;
    for (int s = 0; s <= n; ++s) {
      const float t = float(s) / float(n);
      const int a = int(a0 + (a1 - a0) * t), b = int(b0 + (b1 - b0) * t);
      for (int dy = 0; dy < 2; ++dy)
        for (int dx = 0; dx < 2; ++dx) im.set(a + dx, b + dy, std::uint8_t(r), std::uint8_t(g), std::uint8_t(bl));
    }
  };
  for (const auto& o : scene.objects)
    for (const auto& af : o.affordances) {
      const bool bed = af.kind == Affordance::Kind::BedTop;
      const int r = bed ? 20 : 215, g = bed ? 40 : 25, b = bed ? 190 : 25;
      const float h = af.headingDeg * 3.14159265f / 180.0f, c = std::cos(h), s = std::sin(h);
      auto W2 = [&](float lx, float lz, float& x, float& z) { x = af.center.x() + lx * c + lz * s; z = af.center.z() - lx * s + lz * c; };
      float cx[4], cz[4];
      const float L[4][2] = {{-af.halfWidth, -af.halfDepth}, {af.halfWidth, -af.halfDepth}, {af.halfWidth, af.halfDepth}, {-af.halfWidth, af.halfDepth}};
      for (int q = 0; q < 4; ++q) W2(L[q][0], L[q][1], cx[q], cz[q]);
      for (int q = 0; q < 4; ++q) line(cx[q], cz[q], cx[(q + 1) % 4], cz[(q + 1) % 4], r, g, b);
      float fx, fz;
      W2(0, af.halfDepth + 0.3f, fx, fz);
      line(af.center.x(), af.center.z(), fx, fz, r, g, b);
    }
  // 1 m scale bar.
  const int bar = int(ppm);
  for (int a = 6; a < 6 + bar && a < W; ++a)
    for (int b = H - 10; b < H - 6; ++b) im.set(a, b, 255, 255, 255);
  for (int b = H - 13; b < H - 3; ++b) { im.set(6, b, 255, 255, 255); im.set(5 + bar, b, 255, 255, 255); }
  return im;
}

}  // namespace lm
