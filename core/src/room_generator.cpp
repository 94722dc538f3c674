// RoomGenerator: seeded rooms, parametric or library furniture, non-overlapping placement with
// connectivity-checked corridors. See room_generator.h.
#include "longmotion/room_generator.h"
#include "longmotion/portable_math.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <random>
#include <sstream>

namespace lm {

namespace {

constexpr float kPi = 3.14159265358979f;
constexpr float kWallT = 0.10f, kWallH = 2.6f, kFloorT = 0.10f, kDoorH = 2.1f;

/// Portable uniform float in [0, 1).
struct Rng {
  std::mt19937_64 r;
  explicit Rng(std::uint64_t s) : r(s * 0x9E3779B97F4A7C15ull + 12345) {}
  float u() { return float(double(r() >> 11) * (1.0 / 9007199254740992.0)); }
  float range(float a, float b) { return a + (b - a) * u(); }
  int below(int n) { return std::min(n - 1, int(u() * float(n))); }
};

/// Mesh under construction for one object (local frame).
struct Mesh {
  std::vector<Vec3> v;
  std::vector<Eigen::Vector3i> f;
  void box(Vec3 lo, Vec3 hi) { appendBoxMesh(lo, hi, v, f); }
};

struct Item {
  std::string category;
  Mesh mesh;                 // local frame: footprint centred at the origin, faces +Z, floor y = 0
  float hx = 0, hz = 0;      // footprint half extents
  bool hasSeat = false, hasBed = false;
  Affordance local;          // affordance in the local frame (centre, extent)
  bool againstWall = false;
  std::string source;        // library file or "parametric"
};

// ------------------------------------------------------------------ parametric furniture

Item parametric(const std::string& cat, Rng& rng) {
  Item it;
  it.category = cat;
  it.source = "parametric";
  Mesh& m = it.mesh;
  auto legs = [&](float hx, float hz, float top, float t) {
    for (int sx = -1; sx <= 1; sx += 2)
      for (int sz = -1; sz <= 1; sz += 2)
        m.box(Vec3(sx > 0 ? hx - t : -hx, 0, sz > 0 ? hz - t : -hz), Vec3(sx > 0 ? hx : -hx + t, top, sz > 0 ? hz : -hz + t));
  };
  if (cat == "chair") {
    const float w = rng.range(0.42f, 0.5f), d = rng.range(0.42f, 0.5f), sh = rng.range(0.43f, 0.48f);
    it.hx = w / 2; it.hz = d / 2;
    legs(it.hx, it.hz, sh - 0.04f, 0.04f);
    m.box(Vec3(-it.hx, sh - 0.04f, -it.hz), Vec3(it.hx, sh, it.hz));
    m.box(Vec3(-it.hx, sh, -it.hz), Vec3(it.hx, sh + 0.45f, -it.hz + 0.05f));
    it.hasSeat = true;
    it.local.center = Vec3(0, sh, 0.025f);
    it.local.halfWidth = it.hx;
    it.local.halfDepth = it.hz - 0.025f;
  } else if (cat == "stool") {
    const float w = rng.range(0.32f, 0.4f), sh = rng.range(0.45f, 0.65f);
    it.hx = it.hz = w / 2;
    legs(it.hx, it.hz, sh - 0.04f, 0.035f);
    m.box(Vec3(-it.hx, sh - 0.04f, -it.hz), Vec3(it.hx, sh, it.hz));
    it.hasSeat = true;
    it.local.center = Vec3(0, sh, 0);
    it.local.halfWidth = it.local.halfDepth = it.hx;
  } else if (cat == "bench") {
    const float w = rng.range(1.0f, 1.5f), d = rng.range(0.35f, 0.45f), sh = rng.range(0.43f, 0.47f);
    it.hx = w / 2; it.hz = d / 2;
    m.box(Vec3(-it.hx, 0, -it.hz), Vec3(-it.hx + 0.05f, sh - 0.05f, it.hz));
    m.box(Vec3(it.hx - 0.05f, 0, -it.hz), Vec3(it.hx, sh - 0.05f, it.hz));
    m.box(Vec3(-it.hx, sh - 0.05f, -it.hz), Vec3(it.hx, sh, it.hz));
    it.hasSeat = true;
    it.local.center = Vec3(0, sh, 0);
    it.local.halfWidth = it.hx;
    it.local.halfDepth = it.hz;
    it.againstWall = rng.u() < 0.6f;
  } else if (cat == "sofa") {
    const float w = rng.range(1.6f, 2.4f), d = rng.range(0.85f, 0.95f), sh = rng.range(0.42f, 0.47f);
    const float arm = 0.15f, back = 0.2f;
    it.hx = w / 2; it.hz = d / 2;
    m.box(Vec3(-it.hx + arm, 0.08f, -it.hz + back), Vec3(it.hx - arm, sh, it.hz));          // seat block
    m.box(Vec3(-it.hx, 0.08f, -it.hz), Vec3(it.hx, sh + 0.42f, -it.hz + back));             // backrest
    m.box(Vec3(-it.hx, 0.08f, -it.hz + back), Vec3(-it.hx + arm, sh + 0.18f, it.hz));       // arms
    m.box(Vec3(it.hx - arm, 0.08f, -it.hz + back), Vec3(it.hx, sh + 0.18f, it.hz));
    legs(it.hx, it.hz, 0.08f, 0.05f);
    it.hasSeat = true;
    it.local.center = Vec3(0, sh, (back) / 2);
    it.local.halfWidth = it.hx - arm;
    it.local.halfDepth = it.hz - back / 2;
    it.againstWall = rng.u() < 0.85f;
  } else if (cat == "bed") {
    const bool dbl = rng.u() < 0.6f;
    const float w = dbl ? rng.range(1.4f, 1.8f) : rng.range(0.9f, 1.1f), l = rng.range(1.95f, 2.15f);
    const float top = rng.range(0.48f, 0.58f);
    it.hx = w / 2; it.hz = l / 2;
    m.box(Vec3(-it.hx, 0.0f, -it.hz + 0.06f), Vec3(it.hx, top - 0.2f, it.hz));        // frame
    m.box(Vec3(-it.hx + 0.02f, top - 0.2f, -it.hz + 0.06f), Vec3(it.hx - 0.02f, top, it.hz - 0.02f));  // mattress
    m.box(Vec3(-it.hx, 0.0f, -it.hz), Vec3(it.hx, top + 0.45f, -it.hz + 0.06f));       // headboard
    it.hasBed = true;
    it.local.kind = Affordance::Kind::BedTop;
    it.local.center = Vec3(0, top, 0.03f);
    it.local.halfWidth = it.hx - 0.02f;
    it.local.halfDepth = it.hz - 0.05f;
    it.againstWall = true;
  } else if (cat == "table") {
    const float w = rng.range(0.9f, 1.6f), d = rng.range(0.7f, 0.9f), th = rng.range(0.72f, 0.76f);
    it.hx = w / 2; it.hz = d / 2;
    legs(it.hx, it.hz, th - 0.04f, 0.05f);
    m.box(Vec3(-it.hx, th - 0.04f, -it.hz), Vec3(it.hx, th, it.hz));
    it.againstWall = rng.u() < 0.3f;
  } else if (cat == "coffee_table") {
    const float w = rng.range(0.8f, 1.2f), d = rng.range(0.45f, 0.6f), th = rng.range(0.38f, 0.45f);
    it.hx = w / 2; it.hz = d / 2;
    legs(it.hx, it.hz, th - 0.03f, 0.04f);
    m.box(Vec3(-it.hx, th - 0.03f, -it.hz), Vec3(it.hx, th, it.hz));
  } else {
    throw Error("room generator: unknown furniture category '" + cat + "'");
  }
  return it;
}

// ------------------------------------------------------------------ furniture library

struct LibEntry { std::string file, category; float scale = 1; };

std::vector<LibEntry> readManifest(const std::string& dir) {
  const std::string path = dir + "/manifest.tsv";
  std::ifstream f(path);
  if (!f) throw Error(path + ": cannot open furniture manifest");
  std::string line;
  std::getline(f, line);
  std::vector<LibEntry> out;
  static const std::map<std::string, std::string> catMap = {
      {"chair", "chair"}, {"armchair", "chair"}, {"sofa", "sofa"}, {"bed", "bed"}, {"table", "table"},
      {"desk", "table"}, {"coffee_table", "coffee_table"}, {"bench", "bench"}, {"bench_backrest", "bench"},
      {"stool", "stool"}, {"stool_bar", "stool"}};
  while (std::getline(f, line)) {
    std::vector<std::string> col;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, '\t')) col.push_back(c);
    if (col.size() < 7) continue;
    auto it = catMap.find(col[1]);
    if (it == catMap.end()) continue;
    LibEntry e;
    e.file = dir + "/" + col[0];
    e.category = it->second;
    e.scale = std::strtof(col[6].c_str(), nullptr);
    if (!(e.scale > 0)) throw Error(path + ": bad scale for " + col[0]);
    out.push_back(e);
  }
  if (out.empty()) throw Error(path + ": no usable furniture (chair, sofa, bed, table, bench, stool)");
  return out;
}

Item fromLibrary(const LibEntry& e, std::map<std::string, Scene>& cache) {
  auto c = cache.find(e.file);
  if (c == cache.end()) {
    ImportOptions io;
    io.scale = e.scale;
    c = cache.emplace(e.file, loadScene(e.file, io)).first;
  }
  const Scene& s = c->second;
  Vec3 lo, hi;
  s.bounds(lo, hi);
  Item it;
  it.category = e.category;
  it.source = e.file;
  const Vec3 centre(0.5f * (lo.x() + hi.x()), lo.y(), 0.5f * (lo.z() + hi.z()));
  for (Eigen::Index v = 0; v < s.vertices.rows(); ++v) it.mesh.v.push_back(s.vertices.row(v).transpose() - centre);
  for (Eigen::Index f = 0; f < s.faces.rows(); ++f) it.mesh.f.push_back(s.faces.row(f).transpose());
  it.hx = 0.5f * (hi.x() - lo.x());
  it.hz = 0.5f * (hi.z() - lo.z());
  it.againstWall = e.category == "bed" || e.category == "sofa";
  // Affordances are detected on the placed mesh (detectAffordances); seat/bed flags by category.
  it.hasSeat = e.category == "chair" || e.category == "sofa" || e.category == "bench" || e.category == "stool";
  it.hasBed = e.category == "bed";
  return it;
}

// ------------------------------------------------------------------ placement

struct Rect { float x0, z0, x1, z1; };
bool overlap(const Rect& a, const Rect& b, float gap = 0) {
  return a.x0 < b.x1 + gap && b.x0 < a.x1 + gap && a.z0 < b.z1 + gap && b.z0 < a.z1 + gap;
}
/// World AABB of a local rectangle [lx0, lx1] × [lz0, lz1] rotated by heading h and moved to (px, pz).
Rect worldRect(float lx0, float lx1, float lz0, float lz1, float h, float px, float pz) {
  const float c = pm::cos(h), s = pm::sin(h);
  Rect r{1e9f, 1e9f, -1e9f, -1e9f};
  for (float lx : {lx0, lx1})
    for (float lz : {lz0, lz1}) {
      const float x = px + lx * c + lz * s, z = pz - lx * s + lz * c;
      r.x0 = std::min(r.x0, x); r.x1 = std::max(r.x1, x);
      r.z0 = std::min(r.z0, z); r.z1 = std::max(r.z1, z);
    }
  return r;
}
Vec3 localToWorld(const Vec3& l, float h, float px, float pz) {
  const float c = pm::cos(h), s = pm::sin(h);
  return Vec3(px + l.x() * c + l.z() * s, l.y(), pz - l.x() * s + l.z() * c);
}

/// 5 cm occupancy grid of the interior for the connectivity check.
struct FloorGrid {
  float cell = 0.05f;
  int nx = 0, nz = 0;
  std::vector<unsigned char> blocked;
  FloorGrid(float W, float D, float r) {
    nx = int(std::ceil(W / cell));
    nz = int(std::ceil(D / cell));
    blocked.assign(size_t(nx) * size_t(nz), 0);
    for (int k = 0; k < nz; ++k)
      for (int i = 0; i < nx; ++i) {
        const float x = (float(i) + 0.5f) * cell, z = (float(k) + 0.5f) * cell;
        if (x < r || z < r || x > W - r || z > D - r) blocked[size_t(i) + size_t(nx) * size_t(k)] = 1;
      }
  }
  void block(const Rect& R, float r) {
    for (int k = 0; k < nz; ++k)
      for (int i = 0; i < nx; ++i) {
        const float x = (float(i) + 0.5f) * cell, z = (float(k) + 0.5f) * cell;
        const float dx = std::max({R.x0 - x, 0.0f, x - R.x1}), dz = std::max({R.z0 - z, 0.0f, z - R.z1});
        if (dx * dx + dz * dz < r * r) blocked[size_t(i) + size_t(nx) * size_t(k)] = 1;
      }
  }
  int cellOf(const Vec3& p) const {
    const int i = std::clamp(int(p.x() / cell), 0, nx - 1), k = std::clamp(int(p.z() / cell), 0, nz - 1);
    return i + nx * k;
  }
  /// True if every target cell is free and reachable from the first.
  bool connected(const std::vector<Vec3>& targets) const {
    if (targets.empty()) return true;
    std::vector<unsigned char> seen(blocked.size(), 0);
    const int s = cellOf(targets[0]);
    if (blocked[size_t(s)]) return false;
    std::vector<int> st{s};
    seen[size_t(s)] = 1;
    while (!st.empty()) {
      const int c = st.back();
      st.pop_back();
      const int i = c % nx, k = c / nx;
      const int nb[4] = {i > 0 ? c - 1 : -1, i + 1 < nx ? c + 1 : -1, k > 0 ? c - nx : -1, k + 1 < nz ? c + nx : -1};
      for (int n : nb)
        if (n >= 0 && !seen[size_t(n)] && !blocked[size_t(n)]) { seen[size_t(n)] = 1; st.push_back(n); }
    }
    for (auto& t : targets) if (!seen[size_t(cellOf(t))]) return false;
    return true;
  }
};

void addMesh(Scene& scene, const Mesh& m, float h, float px, float pz, const std::string& name,
             const std::string& cat) {
  Scene part;
  part.vertices.resize(Eigen::Index(m.v.size()), 3);
  for (size_t i = 0; i < m.v.size(); ++i) part.vertices.row(Eigen::Index(i)) = localToWorld(m.v[i], h, px, pz).transpose();
  part.faces.resize(Eigen::Index(m.f.size()), 3);
  for (size_t i = 0; i < m.f.size(); ++i) part.faces.row(Eigen::Index(i)) = m.f[i].transpose();
  part.faceObject.assign(m.f.size(), 0);
  SceneObject o;
  o.name = name;
  o.category = cat;
  o.triangleCount = int(m.f.size());
  o.headingDeg = h * 180.0f / kPi;
  part.objects.push_back(o);
  scene.append(part);
}

}  // namespace

GeneratedRoom generateRoom(const RoomOptions& opt) {
  if (!(opt.minSize >= 2.0f) || !(opt.maxSize <= 20.0f) || opt.minSize > opt.maxSize)
    throw Error("room generator: size range must lie within [2, 20] m");
  Rng rng(opt.seed);
  GeneratedRoom room;
  room.scene.source = "room seed " + std::to_string(opt.seed);
  const float W = std::round(rng.range(opt.minSize, opt.maxSize) * 20.0f) / 20.0f;
  const float D = std::round(rng.range(opt.minSize, opt.maxSize) * 20.0f) / 20.0f;
  room.width = W;
  room.depth = D;
  std::vector<LibEntry> lib;
  std::map<std::string, Scene> cache;
  if (!opt.furnitureDir.empty()) {
    lib = readManifest(opt.furnitureDir);
    room.libraryFurniture = true;
  }

  // Shell: floor slab, walls with one door gap.
  {
    Mesh floor;
    floor.box(Vec3(-kWallT, -kFloorT, -kWallT), Vec3(W + kWallT, 0, D + kWallT));
    addMesh(room.scene, floor, 0, 0, 0, "floor", "floor");
  }
  room.doorWall = rng.below(4);
  const float wallLen = (room.doorWall % 2 == 0) ? W : D;
  const float doorU = rng.range(0.3f + room.doorWidth / 2, wallLen - 0.3f - room.doorWidth / 2);
  for (int w = 0; w < 4; ++w) {
    const bool alongX = w % 2 == 0;
    const float len = alongX ? W : D;
    // Wall segments in u (along the wall), from −T to len + T so corners are closed.
    std::vector<std::pair<float, float>> segs;
    if (w == room.doorWall) {
      segs.push_back({-kWallT, doorU - room.doorWidth / 2});
      segs.push_back({doorU + room.doorWidth / 2, len + kWallT});
    } else {
      segs.push_back({-kWallT, len + kWallT});
    }
    Mesh m;
    auto seg = [&](float u0, float u1, float y0, float y1) {
      if (w == 0) m.box(Vec3(u0, y0, -kWallT), Vec3(u1, y1, 0));
      if (w == 2) m.box(Vec3(u0, y0, D), Vec3(u1, y1, D + kWallT));
      if (w == 3) m.box(Vec3(-kWallT, y0, u0), Vec3(0, y1, u1));
      if (w == 1) m.box(Vec3(W, y0, u0), Vec3(W + kWallT, y1, u1));
    };
    for (auto& s : segs) seg(s.first, s.second, 0, kWallH);
    if (w == room.doorWall) seg(doorU - room.doorWidth / 2, doorU + room.doorWidth / 2, kDoorH, kWallH);
    addMesh(room.scene, m, 0, 0, 0, "wall_" + std::to_string(w), "wall");
  }
  // Door point: 0.5 m inside the door.
  {
    Vec3 p;
    if (room.doorWall == 0) { room.doorCenter = Vec3(doorU, 0, 0); p = Vec3(doorU, 0, 0.5f); }
    if (room.doorWall == 2) { room.doorCenter = Vec3(doorU, 0, D); p = Vec3(doorU, 0, D - 0.5f); }
    if (room.doorWall == 3) { room.doorCenter = Vec3(0, 0, doorU); p = Vec3(0.5f, 0, doorU); }
    if (room.doorWall == 1) { room.doorCenter = Vec3(W, 0, doorU); p = Vec3(W - 0.5f, 0, doorU); }
    room.targets.push_back(p);
  }
  std::vector<Rect> placed;     // furniture footprints
  std::vector<Rect> reserved;   // door and approach zones
  {
    const Vec3& p = room.targets[0];
    reserved.push_back({p.x() - 0.6f, p.z() - 0.6f, p.x() + 0.6f, p.z() + 0.6f});
  }
  FloorGrid grid(W, D, opt.bodyRadius);

  // Furniture list by room area: always at least one seat.
  const float area = W * D;
  const int count = std::clamp(int(std::round(area / 5.0f)) + rng.below(3), 3, 9);
  std::vector<std::string> cats;
  const bool bedroom = rng.u() < 0.4f && area >= 9.0f;
  if (bedroom) cats.push_back("bed");
  cats.push_back(rng.u() < 0.6f ? "sofa" : "chair");
  static const char* pool[] = {"chair", "chair", "table", "coffee_table", "bench", "stool", "sofa", "chair", "stool"};
  while (int(cats.size()) < count) cats.push_back(pool[rng.below(9)]);
  std::map<std::string, int> seen;
  for (const auto& cat : cats) {
    if (cat == "sofa" && seen["sofa"] >= 2) continue;
    Item it;
    if (room.libraryFurniture) {
      std::vector<const LibEntry*> choice;
      for (auto& e : lib) if (e.category == cat) choice.push_back(&e);
      if (choice.empty()) it = parametric(cat, rng);
      else it = fromLibrary(*choice[size_t(rng.below(int(choice.size())))], cache);
    } else {
      it = parametric(cat, rng);
    }
    if (2 * it.hx > W - 0.1f || 2 * it.hz > D - 0.1f) continue;
    for (int attempt = 0; attempt < 80; ++attempt) {
      float h, px, pz;
      if (it.againstWall && attempt < 60) {
        const int w = rng.below(4);
        const float headings[4] = {0, -kPi / 2, kPi, kPi / 2};  // facing into the room
        h = headings[w];
        const float len = (w % 2 == 0) ? W : D;
        const float u = rng.range(it.hx + 0.05f, len - it.hx - 0.05f);
        const float off = it.hz + 0.01f;
        if (w == 0) { px = u; pz = off; }
        else if (w == 2) { px = u; pz = D - off; }
        else if (w == 3) { px = off; pz = u; }
        else { px = W - off; pz = u; }
      } else {
        h = (cat == "chair" || cat == "stool") ? float(rng.below(24)) * kPi / 12.0f : float(rng.below(4)) * kPi / 2;
        px = rng.range(0.1f, W - 0.1f);
        pz = rng.range(0.1f, D - 0.1f);
      }
      const Rect fp = worldRect(-it.hx, it.hx, -it.hz, it.hz, h, px, pz);
      if (fp.x0 < 0.005f || fp.z0 < 0.005f || fp.x1 > W - 0.005f || fp.z1 > D - 0.005f) continue;
      bool bad = false;
      for (auto& r : placed) bad = bad || overlap(fp, r, 0.05f);
      for (auto& r : reserved) bad = bad || overlap(fp, r);
      if (bad) continue;
      // Approach zone and target point.
      Rect zone{0, 0, 0, 0};
      Vec3 target;
      bool hasZone = it.hasSeat || it.hasBed;
      if (it.hasSeat) {
        const float zw = std::max(0.3f, std::min(it.hx, 0.5f));
        zone = worldRect(-zw, zw, it.hz, it.hz + 0.6f, h, px, pz);
        target = localToWorld(Vec3(0, 0, it.hz + 0.35f), h, px, pz);
      } else if (it.hasBed) {
        const float side = rng.u() < 0.5f ? -1.0f : 1.0f;
        zone = worldRect(side > 0 ? it.hx : -it.hx - 0.6f, side > 0 ? it.hx + 0.6f : -it.hx, -it.hz * 0.5f, it.hz, h, px, pz);
        target = localToWorld(Vec3(side * (it.hx + 0.35f), 0, 0.2f * it.hz), h, px, pz);
      }
      if (hasZone) {
        if (zone.x0 < 0 || zone.z0 < 0 || zone.x1 > W || zone.z1 > D) continue;
        for (auto& r : placed) bad = bad || overlap(zone, r);
        if (bad) continue;
      }
      FloorGrid trial = grid;
      trial.block(fp, opt.bodyRadius);
      std::vector<Vec3> tg = room.targets;
      if (hasZone) tg.push_back(target);
      if (!trial.connected(tg)) continue;
      // Accept.
      grid = std::move(trial);
      placed.push_back(fp);
      if (hasZone) { reserved.push_back(zone); room.targets.push_back(target); }
      const std::string name = cat + "_" + std::to_string(seen[cat]++);
      addMesh(room.scene, it.mesh, h, px, pz, name, cat);
      SceneObject& obj = room.scene.objects.back();
      if (room.libraryFurniture && !it.source.empty() && it.source != "parametric") {
        room.scene.updateObjectBounds();
        detectAffordances(room.scene, obj, 0.0f);
      } else if (hasZone) {
        Affordance a = it.local;
        a.kind = it.hasBed ? Affordance::Kind::BedTop : Affordance::Kind::Seat;
        a.center = localToWorld(it.local.center, h, px, pz);
        a.headingDeg = h * 180.0f / kPi;
        obj.affordances.push_back(a);
      }
      break;
    }
  }
  room.scene.updateObjectBounds();
  for (auto& o : room.scene.objects) {
    float hd = std::fmod(o.headingDeg + 540.0f, 360.0f) - 180.0f;  // (−180, 180]
    o.headingDeg = hd;
    for (auto& a : o.affordances) a.headingDeg = hd;
  }
  return room;
}

}  // namespace lm
