// embind layer of the synthesis API. The JS package (index.mjs) is the public surface;
// these functions are its internal, low-level half:
//
//   * Objects live in C++ registries and cross to JS as integer handles (scene, models, result);
//     dispose*(id) frees them. A result keeps its scene alive (shared_ptr), so disposing a scene
//     before its results is safe.
//   * No C++ exception escapes: every entry point catches and returns { error: "<message>" } (the
//     message the CLI prints after "longmotion: error: "); index.mjs turns that into a thrown
//     Error. Nothing is left half-built, so the module stays usable after a failed call.
//   * Arrays come back as fresh typed arrays (copies: heap views detach on memory growth, P11).
//   * The progress callback may return false to cancel; C++ then unwinds with an lm::Error
//     ("synthesize: cancelled"), freeing everything on the way (a JS exception thrown through the
//     C++ frames would skip the destructors, so index.mjs catches callback errors itself).
#include <emscripten/bind.h>
#include <emscripten/heap.h>
#include <malloc.h>
#include <emscripten/val.h>

#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "longmotion/body_model.h"
#include "longmotion/mannequin.h"
#include "longmotion/motion_export.h"
#include "longmotion/room_generator.h"
#include "longmotion/synthesizer.h"

using namespace emscripten;
using json = nlohmann::json;

namespace {

const lm::BodyModel& body() {
  static const lm::BodyModel m = lm::buildMannequin();
  return m;
}
lm::BodyWorkspace& workspace() {
  static lm::BodyWorkspace ws = lm::makeWorkspace(body());
  return ws;
}

template <class T>
val typedArray(const char* type, const T* data, size_t n) {
  val out = val::global(type).new_(n);
  if (n) out.call<void>("set", val(typed_memory_view(n, data)));
  return out;
}
val f32(const float* d, size_t n) { return typedArray("Float32Array", d, n); }

// Uint8Array / ArrayBuffer view → bytes (one copy, straight into the string's buffer).
std::string bytesFrom(const val& arr, const std::string& what) {
  if (!arr.instanceof(val::global("Uint8Array"))) throw lm::Error(what + ": expected a Uint8Array");
  const size_t n = arr["length"].as<size_t>();
  std::string s(n, '\0');
  if (n) val(typed_memory_view(n, reinterpret_cast<unsigned char*>(&s[0]))).call<void>("set", arr);
  return s;
}

// ------------------------------------------------------------------ registries

struct SceneHandle {
  lm::PreparedScene prepared;
  std::string name;
  bool generated = false;
  lm::GeneratedRoom room;  // scene moved out; the rest (door, targets) kept
};
struct ResultHandle {
  std::shared_ptr<const SceneHandle> scene;
  lm::SynthesisRequest request;
  lm::SynthesisResult result;
  json metrics;
};

int nextId = 1;
std::map<int, std::shared_ptr<SceneHandle>> scenes;
std::map<int, std::shared_ptr<lm::SynthesisModels>> models;
std::map<int, std::shared_ptr<ResultHandle>> results;

template <class T>
T& lookup(std::map<int, std::shared_ptr<T>>& reg, int id, const char* kind) {
  auto it = reg.find(id);
  if (it == reg.end()) throw lm::Error(std::string(kind) + " " + std::to_string(id) + " was disposed (or never existed)");
  return *it->second;
}

val errorObject(const std::string& msg) {
  val o = val::object();
  o.set("error", msg);
  return o;
}
template <class F>
val guarded(F&& f) {
  try {
    return f();
  } catch (const lm::Error& e) {
    return errorObject(e.what());
  } catch (const std::bad_alloc&) {
    return errorObject("out of memory");
  } catch (const std::exception& e) {
    return errorObject(std::string("internal: ") + e.what());
  } catch (...) {
    return errorObject("internal: unknown exception");
  }
}

val vec3(const lm::Vec3& v) {
  val a = val::array();
  for (int i = 0; i < 3; ++i) a.call<void>("push", double(v[i]));
  return a;
}
val xz(float x, float z) {
  val a = val::array();
  a.call<void>("push", double(x));
  a.call<void>("push", double(z));
  return a;
}

val sceneInfo(const SceneHandle& h) {
  const lm::Scene& s = h.prepared.scene;
  val o = val::object();
  o.set("name", h.name);
  o.set("triangles", s.triangles());
  lm::Vec3 lo, hi;
  s.bounds(lo, hi);
  o.set("boundsMin", vec3(lo));
  o.set("boundsMax", vec3(hi));
  val objs = val::array(), seats = val::array(), beds = val::array();
  for (size_t i = 0; i < s.objects.size(); ++i) {
    const lm::SceneObject& ob = s.objects[i];
    val x = val::object();
    x.set("name", ob.name);
    x.set("category", ob.category);
    x.set("triangles", ob.triangleCount);
    x.set("boundsMin", vec3(ob.boundsMin));
    x.set("boundsMax", vec3(ob.boundsMax));
    x.set("headingDeg", ob.headingDeg);
    objs.call<void>("push", x);
    for (const lm::Affordance& a : ob.affordances) {
      val af = val::object();
      af.set("object", int(i));
      af.set("center", vec3(a.center));
      af.set("halfWidth", a.halfWidth);
      af.set("halfDepth", a.halfDepth);
      af.set("headingDeg", a.headingDeg);
      (a.kind == lm::Affordance::Kind::Seat ? seats : beds).call<void>("push", af);
    }
  }
  o.set("objects", objs);
  o.set("seats", seats);
  o.set("beds", beds);
  const lm::PreparedScene& p = h.prepared;
  val t = val::object();
  t.set("sdf", p.sdfSeconds);
  t.set("contactIndex", p.contactSeconds);
  t.set("walkable", p.walkSeconds);
  o.set("prepareSeconds", t);
  if (h.generated) {
    val g = val::object();
    g.set("width", h.room.width);
    g.set("depth", h.room.depth);
    g.set("door", xz(h.room.doorCenter.x(), h.room.doorCenter.z()));
    g.set("doorWidth", h.room.doorWidth);
    val targets = val::array();
    for (const lm::Vec3& v : h.room.targets) targets.call<void>("push", xz(v.x(), v.z()));
    g.set("targets", targets);
    o.set("room", g);
  }
  return o;
}

val addScene(std::shared_ptr<SceneHandle> h) {
  const int id = nextId++;
  val o = val::object();
  o.set("id", id);
  o.set("info", sceneInfo(*h));
  scenes[id] = std::move(h);
  return o;
}

// ------------------------------------------------------------------ scenes

val loadScene(val bytes, std::string name, std::string up, double scale) {
  return guarded([&] {
    lm::ImportOptions io;
    if (up != "y" && up != "z") throw lm::Error(name + ": up must be 'y' or 'z', got '" + up + "'");
    io.up = up[0];
    io.scale = float(scale);
    const std::string data = bytesFrom(bytes, name);
    auto h = std::make_shared<SceneHandle>();
    h->name = name;
    h->prepared = lm::prepareScene(lm::loadSceneFromMemory(data, name, io));
    return addScene(std::move(h));
  });
}

val generateRoom(double seed) {
  return guarded([&] {
    if (!(seed >= 0) || seed > 9.007e15 || seed != std::floor(seed))
      throw lm::Error("generateRoom: seed must be an integer in 0..2^53");
    lm::RoomOptions ro;
    ro.seed = std::uint64_t(seed);
    auto h = std::make_shared<SceneHandle>();
    h->room = lm::generateRoom(ro);
    h->generated = true;
    h->name = "room " + std::to_string(ro.seed);
    h->prepared = lm::prepareScene(std::move(h->room.scene));
    h->room.scene = lm::Scene();
    return addScene(std::move(h));
  });
}

val sceneInfoById(int id) {
  return guarded([&] { return sceneInfo(lookup(scenes, id, "scene")); });
}

// Triangle soup for drawing: positions V×3, indices F×3, faceObject F.
val sceneMesh(int id) {
  return guarded([&] {
    const lm::Scene& s = lookup(scenes, id, "scene").prepared.scene;
    std::vector<float> pos(size_t(s.vertices.rows()) * 3);
    for (int i = 0; i < s.vertices.rows(); ++i)
      for (int k = 0; k < 3; ++k) pos[size_t(i) * 3 + k] = s.vertices(i, k);
    std::vector<uint32_t> idx(size_t(s.faces.rows()) * 3);
    for (int i = 0; i < s.faces.rows(); ++i)
      for (int k = 0; k < 3; ++k) idx[size_t(i) * 3 + k] = uint32_t(s.faces(i, k));
    val o = val::object();
    o.set("positions", f32(pos.data(), pos.size()));
    o.set("indices", typedArray("Uint32Array", idx.data(), idx.size()));
    o.set("faceObject", typedArray("Int32Array", s.faceObject.data(), s.faceObject.size()));
    return o;
  });
}

bool disposeScene(int id) { return scenes.erase(id) > 0; }

// ------------------------------------------------------------------ models

val createModels(val prior, val route, val pose, val cvae, val motion, std::string source) {
  return guarded([&] {
    auto m = std::make_shared<lm::SynthesisModels>(lm::SynthesisModels::fromBytes(
        bytesFrom(prior, source + "/pose_prior"), bytesFrom(route, source + "/route"), bytesFrom(pose, source + "/pose"),
        bytesFrom(cvae, source + "/cvae"), source, bytesFrom(motion, source + "/motion_db")));
    const int id = nextId++;
    models[id] = std::move(m);
    val o = val::object();
    o.set("id", id);
    o.set("source", source);
    return o;
  });
}

bool disposeModels(int id) { return models.erase(id) > 0; }

// ------------------------------------------------------------------ synthesis

Eigen::Vector2f point2(const val& a, const std::string& what) {
  if (!a.isArray() || a["length"].as<int>() < 2) throw lm::Error("request: " + what + " must be [x, z]");
  return Eigen::Vector2f(a[0].as<float>(), a[1].as<float>());
}

// The request as normalized by index.mjs (plain numbers and arrays; C++ checks it again).
lm::SynthesisRequest parseRequest(const val& q) {
  lm::SynthesisRequest r;
  r.start = point2(q["start"], "start");
  const val steps = q["steps"];
  if (steps.isString()) {
    r.steps = lm::parseSteps(steps.as<std::string>(), "request: steps");
  } else if (!steps.isUndefined() && !steps.isNull()) {  // [{action, at, seconds?}], checked by index.mjs
    const int n = steps["length"].as<int>();
    for (int i = 0; i < n; ++i) {
      lm::SynthesisStep st;
      st.kind = lm::parseEndAction(steps[i]["action"].as<std::string>(), "request: steps[" + std::to_string(i) + "].action");
      st.at = point2(steps[i]["at"], "steps[" + std::to_string(i) + "].at");
      if (steps[i]["seconds"].isNumber()) st.seconds = steps[i]["seconds"].as<float>();
      r.steps.push_back(st);
    }
  }
  if (r.steps.empty()) r.end = point2(q["end"], "end");
  if (q["start"]["length"].as<int>() >= 3) r.startHeadingDeg = q["start"][2].as<float>();
  if (r.steps.empty() && q["end"]["length"].as<int>() >= 3) r.endHeadingDeg = q["end"][2].as<float>();
  const val via = q["via"];
  if (!via.isUndefined() && !via.isNull()) {
    const int n = via["length"].as<int>();
    for (int i = 0; i < n; ++i) r.via.push_back(point2(via[i], "via[" + std::to_string(i) + "]"));
  }
  r.action = lm::parseEndAction(q["action"].isString() ? q["action"].as<std::string>() : "walk", "request: action");
  const val beta = q["beta"];
  if (!beta.isUndefined() && !beta.isNull()) {
    if (beta["length"].as<int>() != lm::kBetas) throw lm::Error("request: beta must have 10 numbers");
    for (int i = 0; i < lm::kBetas; ++i) r.beta[i] = beta[i].as<float>();
  }
  const double seed = q["seed"].isNumber() ? q["seed"].as<double>() : 1.0;
  if (!(seed >= 0) || seed > 9.007e15 || seed != std::floor(seed)) throw lm::Error("request: seed must be an integer in 0..2^53");
  r.seed = std::uint64_t(seed);
  if (q["candidates"].isNumber()) r.candidates = q["candidates"].as<int>();
  if (q["optimize"].isFalse()) r.optimize = false;
  if (q["footLock"].isFalse()) r.footLock = false;
  if (q["locomotion"].isString()) r.locomotion = lm::parseLocomotion(q["locomotion"].as<std::string>(), "request: locomotion");
  if (q["snap"].isNumber()) r.snap = q["snap"].as<float>();
  if (q["interp"].isTrue()) r.useNetworks = false;
  lm::validateRequest(r);
  return r;
}


// The same summary keys as `longmotion synthesize --json` (rounded the same way).
json summarize(const ResultHandle& h, const lm::SynthesisScores& sc) {
  return json::parse(lm::synthesisSummaryJson(h.scene->name, h.request, h.result, sc));
}

val synthesize(int modelsId, int sceneId, val request, val progress) {
  return guarded([&] {
    const lm::SynthesisModels& m = lookup(models, modelsId, "models");
    auto sceneIt = scenes.find(sceneId);
    if (sceneIt == scenes.end()) throw lm::Error("scene " + std::to_string(sceneId) + " was disposed (or never existed)");
    auto h = std::make_shared<ResultHandle>();
    h->scene = sceneIt->second;
    h->request = parseRequest(request);
    const bool report = progress.typeOf().as<std::string>() == "function";
    lm::SynthesisProgress cb;
    if (report)
      cb = [&progress](const std::string& stage, double f) {
        if (progress(stage, f).isFalse()) throw lm::Error("synthesize: cancelled");
      };
    h->result = lm::synthesize(m, h->scene->prepared, body(), h->request, cb);
    const lm::SynthesisScores sc = lm::scoreSynthesis(body(), h->scene->prepared, h->request, h->result);
    h->metrics = summarize(*h, sc);
    const int id = nextId++;
    results[id] = h;
    const lm::SynthesisResult& res = h->result;
    val o = val::object();
    o.set("id", id);
    o.set("frames", res.motion.numFrames());
    o.set("fps", res.motion.fps);
    o.set("metrics", val::global("JSON").call<val>("parse", h->metrics.dump()));
    val sg = val::array();
    for (size_t k = 0; k < res.subgoalFrames.size(); ++k) {
      val s = val::object();
      const int f = res.subgoalFrames[k];
      s.set("frame", f);
      s.set("t", vec3(res.motion.frames[size_t(f)].t));
      sg.call<void>("push", s);
    }
    o.set("subgoals", sg);
    std::vector<float> path;
    for (const auto& p : res.path.points) { path.push_back(p.x()); path.push_back(p.y()); }
    o.set("path", f32(path.data(), path.size()));
    if (res.sit) {
      val s = val::object();
      s.set("seated", xz(res.sit->seated.x(), res.sit->seated.y()));
      s.set("headingDeg", res.sit->headingDeg);
      s.set("seatHeight", res.sit->seatHeight);
      s.set("approach", xz(res.sit->approach.x(), res.sit->approach.y()));
      o.set("sit", s);
    }
    return o;
  });
}

// Per-frame parameters, row-major: t F×3, r F×6, pose F×126, hands F×24; beta 10.
val resultParams(int id) {
  return guarded([&] {
    const lm::Motion& mo = lookup(results, id, "result").result.motion;
    const size_t F = mo.frames.size();
    std::vector<float> t(F * 3), r(F * 6), pose(F * 126), hands(F * 24);
    for (size_t f = 0; f < F; ++f) {
      const lm::BodyParams& p = mo.frames[f];
      for (int k = 0; k < 3; ++k) t[f * 3 + k] = p.t[k];
      for (int k = 0; k < 6; ++k) r[f * 6 + k] = p.r[k];
      for (int k = 0; k < 126; ++k) pose[f * 126 + k] = p.pose[k];
      for (int k = 0; k < 24; ++k) hands[f * 24 + k] = p.hands[k];
    }
    val o = val::object();
    o.set("t", f32(t.data(), t.size()));
    o.set("r", f32(r.data(), r.size()));
    o.set("pose", f32(pose.data(), pose.size()));
    o.set("hands", f32(hands.data(), hands.size()));
    o.set("beta", f32(mo.beta.data(), lm::kBetas));
    return o;
  });
}

// Joints F×55×3 (world, metres).
val resultJoints(int id) {
  return guarded([&] {
    const lm::Motion& mo = lookup(results, id, "result").result.motion;
    std::vector<float> out(mo.frames.size() * lm::kJoints * 3);
    lm::ForwardOptions fo;
    fo.vertices = false;
    for (size_t f = 0; f < mo.frames.size(); ++f) {
      lm::bodyForward(body(), mo.frames[f], workspace(), fo);
      std::copy(workspace().joints.data(), workspace().joints.data() + lm::kJoints * 3, out.data() + f * lm::kJoints * 3);
    }
    return f32(out.data(), out.size());
  });
}

// Posed vertices of one frame, V×3.
val resultVertices(int id, int frame) {
  return guarded([&] {
    const lm::Motion& mo = lookup(results, id, "result").result.motion;
    if (frame < 0 || frame >= mo.numFrames())
      throw lm::Error("vertices: frame " + std::to_string(frame) + " is outside 0.." + std::to_string(mo.numFrames() - 1));
    lm::bodyForward(body(), mo.frames[size_t(frame)], workspace());
    return f32(workspace().vertices.data(), size_t(workspace().vertices.size()));
  });
}

// GLB bytes: animated body, optionally the scene and the gray sub-goal bodies (the CLI's defaults: both).
val resultGlb(int id, bool withScene, bool withSubgoals) {
  return guarded([&] {
    const ResultHandle& h = lookup(results, id, "result");
    lm::MotionGlbOptions go;
    if (withScene) go.scene = &h.scene->prepared.scene;
    if (withSubgoals) go.subgoalFrames = h.result.subgoalFrames;
    const std::string glb = lm::encodeGlb(lm::makeMotionGlb(body(), h.result.motion, go));
    return typedArray("Uint8Array", reinterpret_cast<const unsigned char*>(glb.data()), glb.size());
  });
}

// Motion JSON (docs/motion-json.md), as the CLI's --motion-json writes it.
val resultJson(int id) {
  return guarded([&] {
    const ResultHandle& h = lookup(results, id, "result");
    lm::MotionDocument doc;
    doc.motion = h.result.motion;
    doc.body = "longmotion mannequin";
    doc.subgoalFrames = h.result.subgoalFrames;
    doc.metrics = h.metrics;
    return val(lm::encodeMotionJson(doc));
  });
}

bool disposeResult(int id) { return results.erase(id) > 0; }

val liveHandles() {
  val o = val::object();
  o.set("scenes", int(scenes.size()));
  o.set("models", int(models.size()));
  o.set("results", int(results.size()));
  o.set("heapBytes", double(emscripten_get_heap_size()));
  o.set("allocatedBytes", double(mallinfo().uordblks));  // bytes in use by malloc (dlmalloc)
  return o;
}

// The body's triangles (for drawing vertices(frame)), F×3.
val bodyFaces() {
  const lm::BodyModel& m = body();
  std::vector<uint32_t> idx(size_t(m.faces.rows()) * 3);
  for (int i = 0; i < m.faces.rows(); ++i)
    for (int k = 0; k < 3; ++k) idx[size_t(i) * 3 + k] = uint32_t(m.faces(i, k));
  return typedArray("Uint32Array", idx.data(), idx.size());
}

}  // namespace

EMSCRIPTEN_BINDINGS(longmotion_api) {
  function("loadScene", &loadScene);
  function("generateRoom", &generateRoom);
  function("sceneInfo", &sceneInfoById);
  function("sceneMesh", &sceneMesh);
  function("disposeScene", &disposeScene);
  function("createModels", &createModels);
  function("disposeModels", &disposeModels);
  function("synthesize", &synthesize);
  function("resultParams", &resultParams);
  function("resultJoints", &resultJoints);
  function("resultVertices", &resultVertices);
  function("resultGlb", &resultGlb);
  function("resultJson", &resultJson);
  function("disposeResult", &disposeResult);
  function("liveHandles", &liveHandles);
  function("bodyFaces", &bodyFaces);
  constant("version", std::string(LONGMOTION_VERSION));
}
