// `longmotion inspect scene` and `longmotion bench scene`.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <random>
#include <thread>

#include <nlohmann/json.hpp>

#include "cli.h"
#include "longmotion/contact_index.h"
#include "longmotion/gltf_export.h"
#include "longmotion/room_generator.h"
#include "longmotion/scene.h"
#include "longmotion/scene_sdf.h"
#include "longmotion/scene_topview.h"
#include "longmotion/walkable_map.h"

namespace lm::cli {

namespace {

using nlohmann::json;
double r4(double x) { return std::round(x * 1e4) / 1e4; }
json vec(const Vec3& v) { return json::array({r4(v.x()), r4(v.y()), r4(v.z())}); }

const char* kInspectHelp =
    "usage: longmotion inspect scene (FILE | --room SEED) [options]\n"
    "  FILE              .glb, .gltf, .obj or .ply scene\n"
    "  --room SEED       generate a room with this seed instead of reading a file\n"
    "  --data DIR        data folder (default $LONGMOTION_DATA or ../shared/data); generated rooms\n"
    "                    use DIR/scenes/furniture when it exists, else parametric furniture\n"
    "  --parametric      generated rooms: always use our parametric furniture\n"
    "  --up y|z          file up axis (default y); --scale S: file units to metres (default 1)\n"
    "  --voxel M         SDF voxel (default 0.02); --budget-mb N: SDF build memory budget (1024)\n"
    "  --threads N       SDF build threads (default 2)\n"
    "  --room-rule auto|yes|no  treat below the floor / outside its footprint as solid (auto: when\n"
    "                    the scene has a floor)\n"
    "  --json            print JSON (triangles, objects, bounds_min, bounds_max, sdf, walkable_m2,\n"
    "                    seats, beds, ...)\n"
    "  --png FILE        top-view floor plan: walkable (green), furniture, seats (red), beds (blue)\n"
    "  --out FILE.glb    write the scene as GLB (static meshes, one per object)\n";

Vec3 colourOf(const std::string& c) {
  if (c == "chair" || c == "sofa" || c == "bench" || c == "stool") return Vec3(0.85f, 0.55f, 0.25f);
  if (c == "bed") return Vec3(0.35f, 0.5f, 0.85f);
  if (c == "table") return Vec3(0.6f, 0.42f, 0.28f);
  if (c == "wall") return Vec3(0.82f, 0.82f, 0.8f);
  if (c == "floor") return Vec3(0.55f, 0.5f, 0.45f);
  return Vec3(0.7f, 0.7f, 0.7f);
}

}  // namespace

int inspectScene(const std::vector<std::string>& argv) {
  Args a(argv, {"json", "help", "parametric"},
         {"room", "data", "png", "out", "up", "scale", "voxel", "budget-mb", "threads", "room-rule"}, "inspect scene");
  if (a.has("help")) { std::printf("%s", kInspectHelp); return 0; }
  const bool haveFile = !a.positional().empty();
  if (haveFile == a.has("room") || a.positional().size() > 1)
    throw Error("inspect scene: give exactly one of FILE or --room SEED (see --help)");
  Scene scene;
  json gen;
  const auto t0 = std::chrono::steady_clock::now();
  if (haveFile) {
    ImportOptions io;
    const std::string up = a.get("up", "y");
    if (up != "y" && up != "z") throw Error("--up: '" + up + "' must be y or z");
    io.up = up[0];
    io.scale = float(a.number("scale", 1.0, 1e-6, 1e6));
    scene = loadScene(a.positional()[0], io);
  } else {
    RoomOptions ro;
    ro.seed = std::uint64_t(a.number("room", 1, 0, 9.007e15));
    if (!a.has("parametric")) {
      const std::string data = a.get("data", defaultDataPath());
      const std::string dir = data + "/scenes/furniture";
      if (std::filesystem::exists(dir + "/manifest.tsv")) ro.furnitureDir = dir;
      else if (a.has("data")) throw Error(dir + "/manifest.tsv: not found (--data must hold scenes/furniture)");
    }
    GeneratedRoom room = generateRoom(ro);
    scene = std::move(room.scene);
    gen = {{"seed", ro.seed},
           {"width_m", r4(room.width)},
           {"depth_m", r4(room.depth)},
           {"door", {{"center", vec(room.doorCenter)}, {"width_m", room.doorWidth}, {"wall", room.doorWall}}},
           {"furniture", room.libraryFurniture ? "library" : "parametric"}};
    json tg = json::array();
    for (auto& t : room.targets) tg.push_back(json::array({r4(t.x()), r4(t.z())}));
    gen["targets_xz"] = tg;
  }
  const double loadS = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  SdfOptions so;
  so.voxel = float(a.number("voxel", 0.02, 0.002, 1.0));
  so.maxBytes = std::size_t(a.number("budget-mb", 1024, 1, 1 << 20) * 1048576.0);
  so.threads = a.integer("threads", 2, 1, 64);
  {
    const std::string rr = a.get("room-rule", "auto");
    if (rr == "yes") so.room = SdfOptions::Room::Yes;
    else if (rr == "no") so.room = SdfOptions::Room::No;
    else if (rr != "auto") throw Error("--room-rule: '" + rr + "' must be auto, yes or no");
  }
  SceneSDF sdf = SceneSDF::build(scene, so);
  WalkableMap walk = WalkableMap::build(sdf);
  Vec3 lo, hi;
  scene.bounds(lo, hi);

  json objs = json::array(), seats = json::array(), beds = json::array();
  for (const auto& o : scene.objects) {
    objs.push_back({{"name", o.name}, {"category", o.category}, {"triangles", o.triangleCount},
                    {"bounds_min", vec(o.boundsMin)}, {"bounds_max", vec(o.boundsMax)}, {"heading_deg", r4(o.headingDeg)}});
    for (const auto& af : o.affordances) {
      json j = {{"object", o.name}, {"category", o.category}, {"center", vec(af.center)}, {"height_m", r4(af.height())},
                {"half_width_m", r4(af.halfWidth)}, {"half_depth_m", r4(af.halfDepth)}, {"heading_deg", r4(af.headingDeg)},
                {"approach_walkable", false}};
      // Is there walkable floor in front (seat) / beside (bed) within 0.8 m?
      const float h = af.headingDeg * float(M_PI) / 180.0f;
      bool ok = false;
      for (float d = af.halfDepth + 0.2f; d <= af.halfDepth + 0.8f && !ok; d += 0.05f) {
        if (af.kind == Affordance::Kind::Seat) {
          ok = walk.walkableAt(af.center.x() + d * std::sin(h), af.center.z() + d * std::cos(h));
        } else {
          for (float s : {-1.0f, 1.0f}) {
            const float dd = af.halfWidth + (d - af.halfDepth);
            ok = ok || walk.walkableAt(af.center.x() + s * dd * std::cos(h), af.center.z() - s * dd * std::sin(h));
          }
        }
      }
      j["approach_walkable"] = ok;
      (af.kind == Affordance::Kind::Seat ? seats : beds).push_back(j);
    }
  }
  json out = {{"source", scene.source},
              {"triangles", scene.triangles()},
              {"object_count", scene.objects.size()},
              {"objects", objs},
              {"bounds_min", vec(lo)},
              {"bounds_max", vec(hi)},
              {"load_s", r4(loadS)},
              {"sdf", {{"voxel_m", so.voxel}, {"dims", json::array({sdf.nx(), sdf.ny(), sdf.nz()})},
                       {"build_s", r4(sdf.buildSeconds())}, {"room", sdf.isRoom()}, {"floor_y", r4(sdf.floorY())},
                       {"origin", vec(sdf.origin())}}},
              {"walkable_m2", r4(walk.area())},
              {"walkable_components", walk.components()},
              {"walkable_largest_m2", r4(walk.components() ? walk.componentCells(0) * double(walk.cell()) * walk.cell() : 0.0)},
              {"seats", seats},
              {"beds", beds}};
  if (!gen.is_null()) out["generated"] = gen;
  if (a.has("png")) {
    writePng(a.get("png"), renderTopView(scene, sdf, walk));
    out["png"] = a.get("png");
  }
  if (a.has("out")) {
    GlbContent content;
    for (const auto& o : scene.objects) {
      GlbStaticMesh m;
      m.name = o.name;
      m.positions = scene.vertices;  // compacted below
      std::vector<int> remap(size_t(scene.vertices.rows()), -1);
      std::vector<int> used;
      m.faces.resize(o.triangleCount, 3);
      for (int f = 0; f < o.triangleCount; ++f)
        for (int c = 0; c < 3; ++c) {
          const int v = scene.faces(o.firstTriangle + f, c);
          if (remap[size_t(v)] < 0) { remap[size_t(v)] = int(used.size()); used.push_back(v); }
          m.faces(f, c) = remap[size_t(v)];
        }
      m.positions.resize(Eigen::Index(used.size()), 3);
      for (size_t i = 0; i < used.size(); ++i) m.positions.row(Eigen::Index(i)) = scene.vertices.row(used[i]);
      const Vec3 c = colourOf(o.category);
      m.color = Eigen::Vector4f(c.x(), c.y(), c.z(), 1.0f);
      content.meshes.push_back(std::move(m));
    }
    writeGlb(a.get("out"), content);
    out["out"] = a.get("out");
  }
  if (a.has("json")) {
    std::printf("%s\n", out.dump(2).c_str());
    return 0;
  }
  std::printf("scene %s\n", scene.source.c_str());
  std::printf("  triangles %d, objects %zu, bounds [%.3f %.3f %.3f] .. [%.3f %.3f %.3f]\n", scene.triangles(),
              scene.objects.size(), lo.x(), lo.y(), lo.z(), hi.x(), hi.y(), hi.z());
  std::printf("  sdf %d x %d x %d at %.3f m, built in %.3f s, room %s, floor y %.3f\n", sdf.nx(), sdf.ny(), sdf.nz(),
              double(so.voxel), sdf.buildSeconds(), sdf.isRoom() ? "yes" : "no", double(sdf.floorY()));
  std::printf("  walkable %.2f m² in %d component(s)\n", walk.area(), walk.components());
  for (const auto& o : scene.objects)
    for (const auto& af : o.affordances)
      std::printf("  %s %-14s (%s) at (%.2f, %.2f) height %.2f m, %.2f x %.2f m, facing %.0f°\n",
                  af.kind == Affordance::Kind::Seat ? "seat" : "bed ", o.name.c_str(), o.category.c_str(),
                  af.center.x(), af.center.z(), af.height(), 2 * af.halfWidth, 2 * af.halfDepth, af.headingDeg);
  if (a.has("png")) std::printf("  wrote %s\n", a.get("png").c_str());
  if (a.has("out")) std::printf("  wrote %s\n", a.get("out").c_str());
  return 0;
}

int benchScene(const std::vector<std::string>& argv) {
  Args a(argv, {"json", "help"}, {"data", "file", "repeat", "threads", "voxel", "lookups"}, "bench scene");
  if (a.has("help")) {
    std::printf(
        "usage: longmotion bench scene [--json] [--data DIR] [--file SCENE] [--repeat N] [--threads N]\n"
        "  SDF build (voxel 2 cm) and ContactIndex (1 cm samples) build for the Drake furnished living room\n"
        "  (DIR/scenes/rooms/drake_furnished_living_room.glb) or --file; lookups per second of both.\n"
        "  --threads N (default 2) is used by both builds.\n");
    return 0;
  }
  const std::string file = a.get("file", a.get("data", defaultDataPath()) + "/scenes/rooms/drake_furnished_living_room.glb");
  const int repeat = a.integer("repeat", 3, 1, 100);
  const int lookups = a.integer("lookups", 1000000, 1000, 100000000);
  auto now = [] { return std::chrono::steady_clock::now(); };
  auto secs = [](auto d) { return std::chrono::duration<double>(d).count(); };
  auto t = now();
  Scene scene = loadScene(file);
  const double loadS = secs(now() - t);
  SdfOptions so;
  so.threads = a.integer("threads", 2, 1, 64);
  so.voxel = float(a.number("voxel", 0.02, 0.002, 1.0));
  std::vector<double> sdfT, kdT, bothT, sdfCpu;
  SceneSDF sdf;
  ContactIndex ci;
  for (int r = 0; r < repeat; ++r) {
    auto t0 = now();
    const std::clock_t c0 = std::clock();
    sdf = SceneSDF::build(scene, so);
    sdfCpu.push_back(double(std::clock() - c0) / CLOCKS_PER_SEC);
    auto t1 = now();
    ContactOptions co;
    co.threads = so.threads;  // --threads applies to both builds
    ci = ContactIndex::build(scene, co);
    auto t2 = now();
    sdfT.push_back(secs(t1 - t0));
    kdT.push_back(secs(t2 - t1));
    bothT.push_back(secs(t2 - t0));
  }
  // SDF lookups with gradient at random points in the grid box.
  Vec3 lo = sdf.origin(), ext(sdf.voxel() * float(sdf.nx()), sdf.voxel() * float(sdf.ny()), sdf.voxel() * float(sdf.nz()));
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> U(0, 1);
  std::vector<Vec3> pts(size_t(std::min(lookups, 1 << 20)));
  for (auto& p : pts) p = lo + Vec3(U(rng) * ext.x(), U(rng) * ext.y(), U(rng) * ext.z());
  double acc = 0;
  t = now();
  for (int i = 0; i < lookups; ++i) {
    Vec3 g;
    acc += sdf.distance(pts[size_t(i) % pts.size()], g);
  }
  const double sdfLps = lookups / secs(now() - t);
  // Contact lookups near the surface (samples displaced by up to 10 cm): the contact term's case.
  const int kdN = std::max(1000, lookups / 5);
  std::vector<Vec3> q(size_t(std::min(kdN, 1 << 18)));
  std::uniform_int_distribution<int> S(0, ci.samples() - 1);
  for (auto& p : q) p = ci.points().row(S(rng)).transpose() + 0.1f * Vec3(U(rng) * 2 - 1, U(rng) * 2 - 1, U(rng) * 2 - 1);
  t = now();
  for (int i = 0; i < kdN; ++i) acc += ci.nearest(q[size_t(i) % q.size()]).distance;
  const double kdLps = kdN / secs(now() - t);
  std::vector<Vec3> far(q.size());
  for (auto& p : far) p = lo + Vec3(U(rng) * ext.x(), U(rng) * ext.y(), U(rng) * ext.z());
  t = now();
  for (int i = 0; i < kdN; ++i) acc += ci.nearest(far[size_t(i) % far.size()]).distance;
  const double kdFarLps = kdN / secs(now() - t);
  auto best = [](const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); };
  double load1 = -1;
  {
    std::ifstream la("/proc/loadavg");
    if (la) la >> load1;
  }
  json out = {{"scene", file},
              {"triangles", scene.triangles()},
              {"load_s", r4(loadS)},
              {"threads", so.threads},
              {"hardware_threads", std::thread::hardware_concurrency()},
              {"loadavg_1min", load1},
              {"repeat", repeat},
              {"sdf", {{"voxel_m", so.voxel}, {"dims", json::array({sdf.nx(), sdf.ny(), sdf.nz()})},
                       {"build_s_best", r4(best(sdfT))}, {"build_s_all", sdfT},
                       {"build_cpu_s_best", r4(best(sdfCpu))}, {"lookups_per_s", std::round(sdfLps)}}},
              {"contact", {{"samples", ci.samples()}, {"spacing_m", ci.spacing()}, {"build_s_best", r4(best(kdT))},
                           {"build_s_all", kdT}, {"nearest_per_s_near_surface", std::round(kdLps)},
                           {"nearest_per_s_random_in_box", std::round(kdFarLps)}}},
              {"sdf_plus_kd_s_best", r4(best(bothT))},
              {"goal_s", 1.0},
              {"checksum", acc}};
  if (a.has("json")) std::printf("%s\n", out.dump(2).c_str());
  else
    std::printf("bench scene %s: SDF %d x %d x %d %.3f s (best of %d), KD %d samples %.3f s, total %.3f s (goal 1 s);\n"
                "  SDF lookups %.2f M/s, nearest %.2f M/s near surface, %.2f M/s anywhere\n",
                file.c_str(), sdf.nx(), sdf.ny(), sdf.nz(), best(sdfT), repeat, ci.samples(), best(kdT), best(bothT),
                sdfLps / 1e6, kdLps / 1e6, kdFarLps / 1e6);
  return 0;
}

}  // namespace lm::cli
