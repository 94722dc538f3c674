// embind layer of the WebAssembly module. For now it exposes the body model; the full JS API
// (scenes, synthesis) grows here (issue: WebAssembly build and the JavaScript API).
#include <emscripten/bind.h>
#include <emscripten/val.h>

#include <memory>

#include "longmotion/body_model.h"
#include "longmotion/mannequin.h"
#include "longmotion/trace.h"

using namespace emscripten;

namespace {

const lm::BodyModel& body() {
  static const lm::BodyModel m = lm::buildMannequin();
  return m;
}

// Copies into a fresh JS typed array (views into the heap detach when memory grows: P11).
val toFloat32Array(const float* data, size_t n) {
  val out = val::global("Float32Array").new_(n);
  out.call<void>("set", val(typed_memory_view(n, data)));
  return out;
}

val bodyInfo() {
  const lm::BodyModel& m = body();
  val o = val::object();
  o.set("name", m.name);
  o.set("joints", lm::kJoints);
  o.set("vertices", m.numVertices());
  o.set("faces", int(m.faces.rows()));
  o.set("stature_m", lm::stature(m, Eigen::Matrix<float, lm::kBetas, 1>::Zero()));
  lm::MeshTopology t = lm::meshTopology(m.vTemplate, m.faces);
  o.set("closed", t.closed);
  return o;
}

// Poses the default body. params: Float32Array of t(3) r(6) pose(126) hands(24) beta(10) = 169.
// Returns { vertices: Float32Array(V*3), joints: Float32Array(55*3) }; throws on a wrong length.
val poseBody(val params) {
  const unsigned n = params["length"].as<unsigned>();
  if (n != 169) throw lm::Error("poseBody: params must have 169 values (t 3, r 6, pose 126, hands 24, beta 10), got " + std::to_string(n));
  std::vector<float> x = vecFromJSArray<float>(params);
  for (float v : x)
    if (!std::isfinite(v)) throw lm::Error("poseBody: params contain NaN or infinity");
  const lm::BodyModel& m = body();
  lm::BodyParams p;
  const float* q = x.data();
  p.t = Eigen::Map<const lm::Vec3>(q); q += 3;
  p.r = Eigen::Map<const lm::Vec6>(q); q += 6;
  for (int i = 0; i < 126; ++i) p.pose[i] = *q++;
  for (int i = 0; i < 24; ++i) p.hands[i] = *q++;
  for (int i = 0; i < 10; ++i) p.beta[i] = *q++;
  static lm::BodyWorkspace ws = lm::makeWorkspace(m);
  lm::bodyForward(m, p, ws);
  val o = val::object();
  o.set("vertices", toFloat32Array(ws.vertices.data(), ws.vertices.size()));
  o.set("joints", toFloat32Array(ws.joints.data(), ws.joints.size()));
  return o;
}

// Errors cross to JS as a message string (the module stays usable after a failed call).
val safeCall(val (*fn)(val), val arg) {
  try {
    return fn(arg);
  } catch (const std::exception& e) {
    val o = val::object();
    o.set("error", std::string(e.what()));
    return o;
  }
}

val poseBodySafe(val params) { return safeCall(poseBody, params); }

}  // namespace

EMSCRIPTEN_BINDINGS(longmotion) {
  function("bodyInfo", &bodyInfo);
  function("poseBody", &poseBodySafe);
  function("setTrace", &lm::setTraceEnabled);
}
