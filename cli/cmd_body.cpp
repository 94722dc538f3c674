// `longmotion inspect body`, `longmotion bench body` and `longmotion demo` (until the synthesis
// exists, the demo writes the default body: rest pose plus sample poses).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <random>

#include "cli.h"
#include "longmotion/body_model.h"
#include "longmotion/gltf_export.h"
#include "longmotion/mannequin.h"
#include "longmotion/rotations.h"
#include "longmotion/smplx_loader.h"

namespace lm::cli {

namespace {

using Beta = Eigen::Matrix<float, kBetas, 1>;

Beta parseBeta(const Args& a) {
  Beta beta = Beta::Zero();
  const auto v = a.floats("beta", kBetas);
  for (size_t i = 0; i < v.size(); ++i) {
    if (v[i] < -5.0f || v[i] > 5.0f)
      throw Error("--beta: component " + std::to_string(i) + " = " + std::to_string(v[i]) +
                  " is out of range [-5, 5]");
    beta[int(i)] = v[i];
  }
  return beta;
}

BodyModel loadBody(const Args& a) { return a.has("smplx") ? loadSmplx(a.get("smplx")) : buildMannequin(); }

// Local rotation of joint j in a BodyParams (j in 1..21) from an axis-angle vector.
void setJoint(BodyParams& p, int j, const Vec3& aa) {
  Mat3 R = axisAngleToMatrix<float>(aa);
  if (j == 0)
    matrixToRot6d<float>(R, p.r.data());
  else
    matrixToRot6d<float>(R, p.pose.data() + 6 * (j - 1));
}

}  // namespace

/// A few recognisable poses for the demo file and benchmarks: rest, walking step, sitting,
/// arms raised with a fist, a turned reach. Angles in radians about the joints' local axes.
std::vector<BodyParams> samplePoses(const Beta& beta) {
  std::vector<BodyParams> out;
  BodyParams rest;
  rest.beta = beta;
  out.push_back(rest);
  BodyParams walk = rest;  // left leg forward, right back, arms swinging
  setJoint(walk, 1, Vec3(-0.45f, 0, 0));
  setJoint(walk, 2, Vec3(0.3f, 0, 0));
  setJoint(walk, 4, Vec3(0.25f, 0, 0));
  setJoint(walk, 5, Vec3(0.5f, 0, 0));
  setJoint(walk, 16, Vec3(0, 0, -1.2f));
  setJoint(walk, 17, Vec3(0, 0, 1.2f));
  setJoint(walk, 18, Vec3(0, -0.3f, 0));
  setJoint(walk, 19, Vec3(0, 0.3f, 0));
  out.push_back(walk);
  BodyParams sit = rest;  // hips and knees at 90°
  setJoint(sit, 1, Vec3(-1.5f, 0, 0.05f));
  setJoint(sit, 2, Vec3(-1.5f, 0, -0.05f));
  setJoint(sit, 4, Vec3(1.5f, 0, 0));
  setJoint(sit, 5, Vec3(1.5f, 0, 0));
  setJoint(sit, 16, Vec3(0, 0, -1.1f));
  setJoint(sit, 17, Vec3(0, 0, 1.1f));
  sit.t = Vec3(0, -0.4f, 0);
  out.push_back(sit);
  BodyParams raise = rest;  // arms up, fists
  setJoint(raise, 16, Vec3(0, 0, 1.2f));
  setJoint(raise, 17, Vec3(0, 0, -1.2f));
  raise.hands.setZero();
  raise.hands[7] = raise.hands[8] = 2.0f;
  raise.hands[kHandPca + 7] = raise.hands[kHandPca + 8] = 2.0f;
  out.push_back(raise);
  BodyParams reach = rest;  // torso twist and forward reach
  setJoint(reach, 0, Vec3(0, 0.6f, 0));
  setJoint(reach, 3, Vec3(0.2f, 0.2f, 0));
  setJoint(reach, 6, Vec3(0.15f, 0.2f, 0));
  setJoint(reach, 16, Vec3(0, 1.1f, 0.3f));
  setJoint(reach, 18, Vec3(0, 0.4f, 0));
  setJoint(reach, 15, Vec3(0.2f, -0.3f, 0));
  out.push_back(reach);
  return out;
}

/// The sample poses side by side, 0.9 m apart along +x, one static body each.
GlbContent samplePoseContent(const BodyModel& model, const Beta& beta) {
  GlbContent content;
  const auto poses = samplePoses(beta);
  for (size_t i = 0; i < poses.size(); ++i) {
    BodyParams p = poses[i];
    p.t.x() += 0.9f * float(i);
    content.bodies.push_back(makeGlbBody(model, beta, {p}, 30.0f, i == 0 ? "rest" : "pose" + std::to_string(i)));
  }
  return content;
}

int inspectBody(const std::vector<std::string>& argv) {
  if (!argv.empty() && (argv[0] == "--help" || argv[0] == "-h")) {
    std::printf(
        "usage: longmotion inspect body [--smplx FILE.npz] [--beta b0,b1,...] [--out FILE.glb] [--json]\n"
        "  Builds the default procedural body (or loads a SMPL-X .npz), shapes it by beta (up to 10\n"
        "  values in [-5, 5]; component 0 = stature) and prints sizes, stature, closedness, skinning\n"
        "  influences and contact parts; --out writes the body in rest pose plus sample poses as GLB.\n");
    return 0;
  }
  Args a(argv, {"json"}, {"smplx", "beta", "out"}, "inspect body");
  if (!a.positional().empty()) throw Error("inspect body: unexpected argument '" + a.positional()[0] + "'");
  const Beta beta = parseBeta(a);
  const auto t0 = std::chrono::steady_clock::now();
  const BodyModel model = loadBody(a);
  const double buildS = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  BodyWorkspace ws = makeWorkspace(model);
  shapeBody(model, beta, ws);
  const MeshTopology topo = meshTopology(ws.vShaped, model.faces);
  int maxInfl = 0;
  for (int v = 0; v < model.numVertices(); ++v) {
    int n = 0;
    for (int k = 0; k < kMaxInfluences; ++k) n += model.skinWeights(v, k) > 0;
    maxInfl = std::max(maxInfl, n);
  }
  nlohmann::json j;
  j["model"] = model.name;
  j["joints"] = kJoints;
  j["vertices"] = model.numVertices();
  j["faces"] = model.faces.rows();
  j["beta"] = std::vector<float>(beta.data(), beta.data() + kBetas);
  j["stature_m"] = stature(model, beta);
  j["closed"] = topo.closed;
  j["oriented"] = topo.oriented;
  j["components"] = topo.components;
  j["volume_m3"] = topo.volume;
  j["max_influences"] = maxInfl;
  j["pose_correctives"] = model.hasCorrectives();
  nlohmann::json parts = nlohmann::json::object();
  for (auto& [name, ids] : model.contactParts) parts[name] = ids.size();
  j["contact_parts"] = parts;
  {
    Eigen::Matrix<float, kJoints, 3, Eigen::RowMajor> J0 = model.jointRegressor * model.vTemplate;
    j["pelvis_height_m"] = J0(0, 1) - model.vTemplate.col(1).minCoeff();
    if (model.name == "mannequin") {
      const auto& ref = mannequinReferenceJoints();
      float err = 0;
      for (int k = 0; k < kJoints; ++k) err = std::max(err, (J0.row(k).transpose() - ref[k]).norm());
      j["rest_joint_max_err_m"] = err;
    }
  }
  j["build_s"] = buildS;
  if (a.has("out")) {
    writeGlb(a.get("out"), samplePoseContent(model, beta));
    j["out"] = a.get("out");
  }
  if (a.has("json")) {
    std::printf("%s\n", j.dump().c_str());
  } else {
    std::printf("body %s: %d joints, %d vertices, %d faces, stature %.3f m, closed %s, max influences %d\n",
                model.name.c_str(), kJoints, model.numVertices(), int(model.faces.rows()),
                j["stature_m"].get<float>(), topo.closed ? "yes" : "no", maxInfl);
    for (auto& [name, ids] : model.contactParts) std::printf("  contact %-16s %zu vertices\n", name.c_str(), ids.size());
    if (j.contains("rest_joint_max_err_m"))
      std::printf("  rest joints vs reference skeleton: max error %.2e m\n", j["rest_joint_max_err_m"].get<float>());
    if (a.has("out")) std::printf("  wrote %s\n", a.get("out").c_str());
  }
  return 0;
}

int benchBody(const std::vector<std::string>& argv) {
  if (!argv.empty() && (argv[0] == "--help" || argv[0] == "-h")) {
    std::printf(
        "usage: longmotion bench body [--frames N] [--smplx FILE.npz] [--json]\n"
        "  Skinning forward and forward+backward over N frames (default 100) of random poses of the\n"
        "  default body, milliseconds per frame, with sparse (<= 4 influences) and dense (V x 55)\n"
        "  weights in the same run. Single thread.\n");
    return 0;
  }
  Args a(argv, {"json"}, {"frames", "smplx"}, "bench body");
  const int frames = a.integer("frames", 100, 1, 100000);
  const BodyModel model = loadBody(a);
  const Eigen::MatrixXf dense = denseSkinWeights(model);
  std::mt19937 rng(7);
  std::normal_distribution<float> n01(0, 1);
  std::vector<BodyParams> poses(frames);
  for (auto& p : poses) {
    setJoint(p, 0, Vec3(0.2f * n01(rng), 3 * n01(rng), 0.2f * n01(rng)));
    for (int j = 1; j <= kBodyJoints; ++j) setJoint(p, j, Vec3(0.3f * n01(rng), 0.3f * n01(rng), 0.3f * n01(rng)));
    for (int k = 0; k < 2 * kHandPca; ++k) p.hands[k] = n01(rng);
    p.t = Vec3(n01(rng), 0, n01(rng));
  }
  Points dV = Points::Constant(model.numVertices(), 3, 1e-3f);
  BodyWorkspace ws = makeWorkspace(model);
  BodyGrad g;
  auto run = [&](bool useDense, bool backward) {
    ForwardOptions o;
    o.denseWeights = useDense ? &dense : nullptr;
    double best = 1e30, checksum = 0;
    for (int rep = 0; rep < 3; ++rep) {
      const auto t0 = std::chrono::steady_clock::now();
      for (const auto& p : poses) {
        bodyForward(model, p, ws, o);
        if (backward) bodyBackward(model, p, ws, &dV, nullptr, g, false, o.denseWeights);
        checksum += ws.vertices(0, 0) + (backward ? g.t[0] : 0);
      }
      best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
    if (!std::isfinite(checksum)) throw Error("bench body: non-finite result");
    return 1000.0 * best / frames;
  };
  nlohmann::json j;
  j["model"] = model.name;
  j["vertices"] = model.numVertices();
  j["frames"] = frames;
  j["threads"] = 1;
  j["sparse_forward_ms_per_frame"] = run(false, false);
  j["sparse_forward_backward_ms_per_frame"] = run(false, true);
  j["dense_forward_ms_per_frame"] = run(true, false);
  j["dense_forward_backward_ms_per_frame"] = run(true, true);
  j["dense_over_sparse_forward"] = j["dense_forward_ms_per_frame"].get<double>() / j["sparse_forward_ms_per_frame"].get<double>();
  j["dense_over_sparse_forward_backward"] =
      j["dense_forward_backward_ms_per_frame"].get<double>() / j["sparse_forward_backward_ms_per_frame"].get<double>();
  if (a.has("json")) {
    std::printf("%s\n", j.dump().c_str());
  } else {
    std::printf("bench body (%s, %d vertices, %d frames, 1 thread), best of 3:\n", model.name.c_str(),
                model.numVertices(), frames);
    std::printf("  sparse  forward %.3f ms/frame, forward+backward %.3f ms/frame\n",
                j["sparse_forward_ms_per_frame"].get<double>(), j["sparse_forward_backward_ms_per_frame"].get<double>());
    std::printf("  dense   forward %.3f ms/frame, forward+backward %.3f ms/frame\n",
                j["dense_forward_ms_per_frame"].get<double>(), j["dense_forward_backward_ms_per_frame"].get<double>());
  }
  return 0;
}

int inspectPoses(const std::vector<std::string>& argv) {
  if (!argv.empty() && (argv[0] == "--help" || argv[0] == "-h")) {
    std::printf(
        "usage: longmotion inspect poses [--out FILE.glb] [--beta b0,...]\n"
        "  The default body in its rest pose and sample poses side by side, plus one animated body\n"
        "  cycling through them (default out/body.glb).\n");
    return 0;
  }
  Args a(argv, {}, {"out", "beta"}, "inspect poses");
  const std::string out = a.get("out", "out/body.glb");
  const Beta beta = parseBeta(a);
  const BodyModel model = buildMannequin();
  const auto poses = samplePoses(beta);
  GlbContent content = samplePoseContent(model, beta);
  // animated body: 1 s per pose, slerp between consecutive sample poses, 30 fps
  std::vector<BodyParams> anim;
  const int per = 30;
  for (size_t i = 0; i < poses.size(); ++i) {
    const BodyParams& A = poses[i];
    const BodyParams& B = poses[(i + 1) % poses.size()];
    for (int f = 0; f < per; ++f) {
      const float u = float(f) / per;
      BodyParams p = A;
      auto blend6 = [&](const float* xa, const float* xb, float* xo) {
        const Eigen::Quaternionf qa = matrixToQuaternion<float>(rot6dToMatrix(xa));
        const Eigen::Quaternionf qb = matrixToQuaternion<float>(rot6dToMatrix(xb));
        matrixToRot6d<float>(slerp(qa, qb, u).toRotationMatrix(), xo);
      };
      blend6(A.r.data(), B.r.data(), p.r.data());
      for (int j = 0; j < kBodyJoints; ++j) blend6(A.pose.data() + 6 * j, B.pose.data() + 6 * j, p.pose.data() + 6 * j);
      p.hands = (1 - u) * A.hands + u * B.hands;
      p.t = (1 - u) * A.t + u * B.t + Vec3(0, 0, -1.2f);
      anim.push_back(p);
    }
  }
  content.bodies.push_back(makeGlbBody(model, beta, anim, 30.0f, "animated"));
  writeGlb(out, content);
  std::printf("inspect poses: default body (%s, %d vertices, stature %.3f m): %zu sample poses + %zu-frame animation -> %s\n",
              model.name.c_str(), model.numVertices(), stature(model, beta), poses.size(), anim.size(), out.c_str());
  return 0;
}

}  // namespace lm::cli
