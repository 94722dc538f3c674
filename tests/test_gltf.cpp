// GLB export: structure read back with tinygltf, glTF skinning reproduces our LBS, and the
// Khronos glTF validator (npm gltf-validator via tests/js/validate_glb.mjs) reports 0 errors.
#define BOOST_TEST_MODULE gltf
#include <boost/test/unit_test.hpp>

#include <tiny_gltf.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <sys/stat.h>
#include <sys/wait.h>

#include "longmotion/gltf_export.h"
#include "longmotion/mannequin.h"
#include "longmotion/rotations.h"
#include "synthetic_body.h"

namespace {

const int kFrames = 5;

tinygltf::Model load(const std::string& glb) {
  tinygltf::TinyGLTF t;
  tinygltf::Model m;
  std::string err, warn;
  bool ok = t.LoadBinaryFromMemory(&m, &err, &warn, reinterpret_cast<const unsigned char*>(glb.data()),
                                   static_cast<unsigned>(glb.size()));
  BOOST_REQUIRE_MESSAGE(ok, "tinygltf failed to load: " << err);
  BOOST_CHECK_MESSAGE(warn.empty(), "tinygltf warning: " << warn);
  return m;
}

template <class T>
std::vector<T> read(const tinygltf::Model& m, int accessor, int components) {
  const tinygltf::Accessor& a = m.accessors.at(size_t(accessor));
  const tinygltf::BufferView& bv = m.bufferViews.at(size_t(a.bufferView));
  const auto& buf = m.buffers.at(size_t(bv.buffer)).data;
  BOOST_REQUIRE(bv.byteStride == 0 || bv.byteStride == sizeof(T) * size_t(components));
  BOOST_REQUIRE_EQUAL((bv.byteOffset + a.byteOffset) % 4, 0u);
  size_t bytes = a.count * sizeof(T) * size_t(components);
  BOOST_REQUIRE(a.byteOffset + bytes <= bv.byteLength);
  BOOST_REQUIRE(bv.byteOffset + bv.byteLength <= buf.size());
  std::vector<T> out(a.count * size_t(components));
  std::memcpy(out.data(), buf.data() + bv.byteOffset + a.byteOffset, bytes);
  return out;
}

lm::GlbStaticMesh groundQuad() {
  lm::GlbStaticMesh q;
  q.name = "floor";
  q.positions.resize(4, 3);
  q.positions << -2, 0, -2, 2, 0, -2, 2, 0, 2, -2, 0, 2;
  q.faces.resize(2, 3);
  q.faces << 0, 2, 1, 0, 3, 2;
  return q;
}

std::string outPath(const std::string& name) { return std::string(LM_BINARY_DIR) + "/test_gltf_" + name; }

bool validatorInstalled() {
  struct stat st;
  std::string p = std::string(LM_SOURCE_DIR) + "/web/node_modules/gltf-validator/package.json";
  return stat(p.c_str(), &st) == 0;
}

// Runs the Khronos validator on a GLB; returns its exit code and stores its summary output.
int runValidator(const std::string& glbPath, std::string& output) {
  std::string log = glbPath + ".validator.txt";
  std::string cmd = "node '" + std::string(LM_SOURCE_DIR) + "/tests/js/validate_glb.mjs' '" + glbPath + "' > '" + log +
                    "' 2>&1";
  int rc = std::system(cmd.c_str());
  std::ifstream f(log);
  std::stringstream ss;
  ss << f.rdbuf();
  output = ss.str();
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

void writeBytes(const std::string& path, const std::string& bytes) {
  std::ofstream f(path, std::ios::binary);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// glTF skinning of vertex data at animation frame f (node TRS from the sampled keys).
lm::Points gltfSkinnedVertices(const tinygltf::Model& m, int frame) {
  const tinygltf::Skin& skin = m.skins.at(0);
  const size_t N = m.nodes.size();
  std::vector<Eigen::Matrix4d> local(N, Eigen::Matrix4d::Identity());
  std::vector<Eigen::Quaterniond> rot(N, Eigen::Quaterniond::Identity());
  std::vector<Eigen::Vector3d> tr(N, Eigen::Vector3d::Zero());
  for (size_t i = 0; i < N; ++i) {
    const auto& n = m.nodes[i];
    if (n.translation.size() == 3) tr[i] = Eigen::Vector3d(n.translation[0], n.translation[1], n.translation[2]);
    if (n.rotation.size() == 4) rot[i] = Eigen::Quaterniond(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2]);
  }
  const tinygltf::Animation& an = m.animations.at(0);
  for (const auto& c : an.channels) {
    const auto& s = an.samplers.at(size_t(c.sampler));
    if (c.target_path == "rotation") {
      auto q = read<float>(m, s.output, 4);
      const float* p = q.data() + 4 * frame;
      rot[size_t(c.target_node)] = Eigen::Quaterniond(p[3], p[0], p[1], p[2]);
    } else if (c.target_path == "translation") {
      auto t = read<float>(m, s.output, 3);
      const float* p = t.data() + 3 * frame;
      tr[size_t(c.target_node)] = Eigen::Vector3d(p[0], p[1], p[2]);
    }
  }
  std::vector<int> parent(N, -1);
  for (size_t i = 0; i < N; ++i)
    for (int ch : m.nodes[i].children) parent[size_t(ch)] = int(i);
  std::vector<Eigen::Matrix4d> global(N);
  std::vector<bool> done(N, false);
  std::function<void(int)> eval = [&](int i) {
    if (done[size_t(i)]) return;
    Eigen::Matrix4d L = Eigen::Matrix4d::Identity();
    L.topLeftCorner<3, 3>() = rot[size_t(i)].normalized().toRotationMatrix();
    L.topRightCorner<3, 1>() = tr[size_t(i)];
    if (parent[size_t(i)] >= 0) {
      eval(parent[size_t(i)]);
      global[size_t(i)] = global[size_t(parent[size_t(i)])] * L;
    } else {
      global[size_t(i)] = L;
    }
    done[size_t(i)] = true;
  };
  auto ibm = read<float>(m, skin.inverseBindMatrices, 16);
  std::vector<Eigen::Matrix4d> jm(skin.joints.size());
  for (size_t j = 0; j < skin.joints.size(); ++j) {
    eval(skin.joints[j]);
    Eigen::Matrix4d B = Eigen::Map<const Eigen::Matrix4f>(ibm.data() + 16 * j).cast<double>();  // column-major
    jm[j] = global[size_t(skin.joints[j])] * B;
  }
  const auto& prim = m.meshes.at(0).primitives.at(0);
  auto pos = read<float>(m, prim.attributes.at("POSITION"), 3);
  auto jo = read<uint16_t>(m, prim.attributes.at("JOINTS_0"), 4);
  auto we = read<float>(m, prim.attributes.at("WEIGHTS_0"), 4);
  const size_t V = pos.size() / 3;
  lm::Points out(static_cast<Eigen::Index>(V), 3);
  for (size_t v = 0; v < V; ++v) {
    Eigen::Matrix4d T = Eigen::Matrix4d::Zero();
    for (int k = 0; k < 4; ++k) T += double(we[4 * v + size_t(k)]) * jm[jo[4 * v + size_t(k)]];
    Eigen::Vector4d p(pos[3 * v], pos[3 * v + 1], pos[3 * v + 2], 1.0);
    out.row(Eigen::Index(v)) = (T * p).head<3>().cast<float>().transpose();
  }
  return out;
}

void checkStructure(const tinygltf::Model& m, const lm::BodyModel& model, const lm::GlbBody& body, int frames) {
  const int V = model.numVertices();
  BOOST_REQUIRE_EQUAL(m.skins.size(), 1u);
  BOOST_REQUIRE_EQUAL(m.meshes.size(), 2u);  // body + floor
  BOOST_REQUIRE_EQUAL(m.nodes.size(), size_t(1 + lm::kJoints + 1));
  BOOST_REQUIRE_EQUAL(m.scenes.size(), 1u);
  BOOST_CHECK_EQUAL(m.scenes[0].nodes.size(), 3u);  // skinned mesh node, pelvis, floor
  const tinygltf::Skin& skin = m.skins[0];
  BOOST_REQUIRE_EQUAL(skin.joints.size(), size_t(lm::kJoints));
  BOOST_CHECK_EQUAL(skin.skeleton, skin.joints[0]);
  // joint names and the hierarchy by kJointParents
  for (int j = 0; j < lm::kJoints; ++j) {
    const auto& n = m.nodes.at(size_t(skin.joints[size_t(j)]));
    BOOST_CHECK_EQUAL(n.name, lm::kJointNames[size_t(j)]);
    BOOST_CHECK(n.mesh < 0 && n.skin < 0);
    for (int c : n.children) {
      auto it = std::find(skin.joints.begin(), skin.joints.end(), c);
      BOOST_REQUIRE(it != skin.joints.end());
      BOOST_CHECK_EQUAL(lm::kJointParents[size_t(it - skin.joints.begin())], j);
    }
    // rest local translation J_i - J_parent
    Eigen::Vector3f t = body.restJoints.row(j).transpose();
    if (lm::kJointParents[size_t(j)] >= 0) t -= body.restJoints.row(lm::kJointParents[size_t(j)]).transpose();
    BOOST_REQUIRE_EQUAL(n.translation.size(), 3u);
    for (int k = 0; k < 3; ++k) BOOST_CHECK_SMALL(n.translation[size_t(k)] - double(t[k]), 1e-6);
  }
  // the skinned mesh node: a scene root, untransformed, not a joint
  int meshNode = -1;
  for (size_t i = 0; i < m.nodes.size(); ++i)
    if (m.nodes[i].skin == 0) meshNode = int(i);
  BOOST_REQUIRE(meshNode >= 0);
  BOOST_CHECK(std::find(m.scenes[0].nodes.begin(), m.scenes[0].nodes.end(), meshNode) != m.scenes[0].nodes.end());
  BOOST_CHECK(m.nodes[size_t(meshNode)].translation.empty() && m.nodes[size_t(meshNode)].rotation.empty() &&
              m.nodes[size_t(meshNode)].matrix.empty());
  // inverse bind matrices translate(-J_i)
  auto ibm = read<float>(m, skin.inverseBindMatrices, 16);
  BOOST_REQUIRE_EQUAL(ibm.size(), size_t(16 * lm::kJoints));
  for (int j = 0; j < lm::kJoints; ++j) {
    Eigen::Map<const Eigen::Matrix4f> B(ibm.data() + 16 * j);
    Eigen::Matrix4f E = Eigen::Matrix4f::Identity();
    E.topRightCorner<3, 1>() = -body.restJoints.row(j).transpose();
    BOOST_CHECK_SMALL((B - E).cwiseAbs().maxCoeff(), 1e-6f);
  }
  // mesh attributes
  const auto& prim = m.meshes[size_t(m.nodes[size_t(meshNode)].mesh)].primitives.at(0);
  for (const char* a : {"POSITION", "NORMAL", "JOINTS_0", "WEIGHTS_0"}) BOOST_REQUIRE(prim.attributes.count(a));
  const auto& pa = m.accessors[size_t(prim.attributes.at("POSITION"))];
  BOOST_CHECK_EQUAL(pa.count, size_t(V));
  BOOST_CHECK_EQUAL(pa.minValues.size(), 3u);
  BOOST_CHECK_EQUAL(pa.maxValues.size(), 3u);
  BOOST_CHECK_EQUAL(m.accessors[size_t(prim.attributes.at("JOINTS_0"))].componentType, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT);
  BOOST_CHECK_EQUAL(m.accessors[size_t(prim.indices)].count, size_t(3 * model.faces.rows()));
  auto jo = read<uint16_t>(m, prim.attributes.at("JOINTS_0"), 4);
  auto we = read<float>(m, prim.attributes.at("WEIGHTS_0"), 4);
  auto nr = read<float>(m, prim.attributes.at("NORMAL"), 3);
  double worstSum = 0, worstNormal = 0;
  for (int v = 0; v < V; ++v) {
    double s = 0;
    int nz = 0;
    for (int k = 0; k < 4; ++k) {
      BOOST_REQUIRE(jo[size_t(4 * v + k)] < lm::kJoints);
      float w = we[size_t(4 * v + k)];
      BOOST_REQUIRE(w >= 0);
      s += w;
      nz += w > 0;
    }
    BOOST_REQUIRE(nz >= 1 && nz <= 4);
    worstSum = std::max(worstSum, std::abs(s - 1));
    Eigen::Vector3d n(nr[size_t(3 * v)], nr[size_t(3 * v + 1)], nr[size_t(3 * v + 2)]);
    worstNormal = std::max(worstNormal, std::abs(n.norm() - 1));
  }
  BOOST_CHECK_SMALL(worstSum, 1e-6);
  BOOST_CHECK_SMALL(worstNormal, 1e-6);
  // animation
  if (frames == 0) {
    BOOST_CHECK(m.animations.empty());
    return;
  }
  BOOST_REQUIRE_EQUAL(m.animations.size(), 1u);
  const auto& an = m.animations[0];
  BOOST_CHECK_EQUAL(an.name, "motion");
  BOOST_CHECK_EQUAL(an.channels.size(), size_t(lm::kJoints + 1));
  int rotations = 0, translations = 0;
  for (const auto& c : an.channels) {
    const auto& s = an.samplers.at(size_t(c.sampler));
    BOOST_CHECK_EQUAL(s.interpolation, "LINEAR");
    const auto& in = m.accessors.at(size_t(s.input));
    BOOST_CHECK_EQUAL(in.count, size_t(frames));
    BOOST_REQUIRE_EQUAL(in.minValues.size(), 1u);
    BOOST_CHECK_EQUAL(in.minValues[0], 0.0);
    BOOST_CHECK_CLOSE(in.maxValues.at(0), double(float((frames - 1) / 30.0)), 1e-4);
    BOOST_CHECK_EQUAL(m.accessors.at(size_t(s.output)).count, size_t(frames));
    if (c.target_path == "rotation") {
      ++rotations;
      auto q = read<float>(m, s.output, 4);
      for (int f = 0; f < frames; ++f) {
        double l = Eigen::Vector4d(q[size_t(4 * f)], q[size_t(4 * f + 1)], q[size_t(4 * f + 2)], q[size_t(4 * f + 3)]).norm();
        BOOST_CHECK_SMALL(l - 1, 1e-6);
      }
    } else if (c.target_path == "translation") {
      ++translations;
      BOOST_CHECK_EQUAL(c.target_node, skin.joints[0]);
    }
  }
  BOOST_CHECK_EQUAL(rotations, lm::kJoints);
  BOOST_CHECK_EQUAL(translations, 1);
}

}  // namespace

BOOST_AUTO_TEST_CASE(synthetic_body_round_trip) {
  lm::BodyModel model = synth::syntheticBody(true);
  auto frames = synth::sampleFrames(kFrames);
  Eigen::Matrix<float, lm::kBetas, 1> beta;
  beta << 0.5f, -1.f, 0.2f, 0, 0, 0.3f, 0, 0, 0, -0.4f;
  for (auto& f : frames) f.beta = beta;
  lm::GlbContent c;
  c.bodies.push_back(lm::makeGlbBody(model, beta, frames, 30.f, "body"));
  c.meshes.push_back(groundQuad());
  std::string glb = lm::encodeGlb(c);
  BOOST_REQUIRE(glb.size() > 1000);
  BOOST_CHECK_EQUAL(glb.substr(0, 4), "glTF");
  tinygltf::Model m = load(glb);
  checkStructure(m, model, c.bodies[0], kFrames);
  // glTF skinning of each frame == our forward pass without pose correctives
  lm::BodyWorkspace ws = lm::makeWorkspace(model);
  lm::ForwardOptions opts;
  opts.correctives = false;
  for (int f = 0; f < kFrames; ++f) {
    lm::bodyForward(model, frames[size_t(f)], ws, opts);
    lm::Points g = gltfSkinnedVertices(m, f);
    float err = (g - ws.vertices).cwiseAbs().maxCoeff();
    BOOST_CHECK_MESSAGE(err < 1e-4f, "frame " << f << ": glTF skinning differs from bodyForward by " << err << " m");
  }
  // the static mesh keeps its world positions
  const auto& floorPrim = m.meshes[1].primitives.at(0);
  auto fp = read<float>(m, floorPrim.attributes.at("POSITION"), 3);
  BOOST_CHECK_EQUAL(fp.size(), 12u);
  BOOST_CHECK_EQUAL(fp[6], 2.f);
  BOOST_CHECK(m.materials.size() == 2u);
}

BOOST_AUTO_TEST_CASE(static_body_and_errors) {
  lm::BodyModel model = synth::syntheticBody(false);
  lm::GlbContent c;
  c.bodies.push_back(lm::makeGlbBody(model, Eigen::Matrix<float, lm::kBetas, 1>::Zero(), {}, 30.f, "body"));
  c.meshes.push_back(groundQuad());
  tinygltf::Model m = load(lm::encodeGlb(c));
  checkStructure(m, model, c.bodies[0], 0);

  auto err = [](const lm::GlbContent& x) {
    try {
      lm::encodeGlb(x);
    } catch (const lm::Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  BOOST_CHECK(!err(lm::GlbContent{}).empty());
  lm::GlbContent bad = c;
  bad.bodies[0].rotations.resize(3);
  BOOST_CHECK(err(bad).find("rotations") != std::string::npos);
  bad = c;
  bad.bodies[0].faces(0, 0) = 100000;
  BOOST_CHECK(err(bad).find("face index") != std::string::npos);
  bad = c;
  bad.meshes[0].faces(1, 2) = -1;
  BOOST_CHECK(err(bad).find("floor") != std::string::npos);
  bad = c;
  bad.bodies[0].skinWeights.row(3).setZero();
  BOOST_CHECK(err(bad).find("vertex 3") != std::string::npos);

  // writeGlb: atomic write, readable; an unwritable path names the path
  std::string path = outPath("static.glb");
  lm::writeGlb(path, c);
  std::ifstream f(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  BOOST_CHECK(bytes == lm::encodeGlb(c));
  std::string e;
  try {
    lm::writeGlb("/proc/definitely/not/here.glb", c);
  } catch (const lm::Error& x) {
    e = x.what();
  }
  BOOST_CHECK_MESSAGE(e.find("/proc/definitely/not/here.glb") == 0, e);
}

BOOST_AUTO_TEST_CASE(khronos_validator_reports_no_errors) {
  if (!validatorInstalled()) {
    BOOST_TEST_MESSAGE("SKIPPED: web/node_modules/gltf-validator is missing (run the setup: cd web && npm ci)");
    return;
  }
  std::vector<std::pair<std::string, lm::GlbContent>> cases;
  {
    lm::BodyModel syn = synth::syntheticBody(true);
    lm::GlbContent c;
    c.bodies.push_back(lm::makeGlbBody(syn, Eigen::Matrix<float, lm::kBetas, 1>::Zero(), synth::sampleFrames(kFrames), 30.f, "body"));
    c.meshes.push_back(groundQuad());
    cases.emplace_back("synthetic_animated.glb", c);
    lm::GlbContent s;
    s.bodies.push_back(lm::makeGlbBody(syn, Eigen::Matrix<float, lm::kBetas, 1>::Zero(), {}, 30.f, "body"));
    cases.emplace_back("synthetic_static.glb", s);
    lm::GlbContent two = c;
    two.bodies.push_back(lm::makeGlbBody(syn, Eigen::Matrix<float, lm::kBetas, 1>::Constant(1.f), synth::sampleFrames(kFrames, 9), 30.f, "second"));
    two.bodies[1].color = Eigen::Vector4f(0.3f, 0.4f, 0.8f, 1.f);
    cases.emplace_back("synthetic_two_bodies.glb", two);
  }
  {
    lm::BodyModel man = lm::buildMannequin();
    lm::GlbContent c;
    auto frames = synth::sampleFrames(kFrames, 4);
    c.bodies.push_back(lm::makeGlbBody(man, Eigen::Matrix<float, lm::kBetas, 1>::Zero(), frames, 30.f, "mannequin"));
    c.meshes.push_back(groundQuad());
    cases.emplace_back("mannequin_animated.glb", c);
  }
  for (const auto& [name, content] : cases) {
    std::string path = outPath(name);
    lm::writeGlb(path, content);
    std::string out;
    int rc = runValidator(path, out);
    BOOST_TEST_MESSAGE(out);
    BOOST_CHECK_MESSAGE(rc == 0, "glTF validator on " << name << " exited " << rc << ":\n" << out);
    BOOST_CHECK(out.find(" 0 errors") != std::string::npos);
  }
}
