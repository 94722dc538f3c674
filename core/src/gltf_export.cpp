// GLB export with tinygltf 2.7 (see gltf_export.h for the contract).
//
// Layout of one file:
//   scene roots: per body a skinned mesh node (no transform, not in the skeleton, as the
//   validator wants) and the body's joint hierarchy root (pelvis); then one node per static mesh.
//   One buffer; one buffer view per accessor, each 4-byte aligned; vertex views have target
//   ARRAY_BUFFER, index views ELEMENT_ARRAY_BUFFER, inverse bind matrices / animation data none.
//   Joints 0..54 of a body are its skin's joints in SMPL-X order, so JOINTS_0 holds joint indices.
//   Unused influence slots have joint 0 and weight 0; weights are renormalized so their float sum
//   is 1 to float precision. One animation with LINEAR samplers: a shared time accessor per body,
//   one rotation channel per joint (unit quaternions, hemisphere-continuous), and the root's
//   translation J_0 + t. Pose correctives cannot be expressed in glTF skinning and are omitted.
#include "longmotion/gltf_export.h"

#include <tiny_gltf.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>

#include "longmotion/atomic_write.h"
#include "longmotion/rotations.h"

namespace lm {
namespace {

class Builder {
 public:
  tinygltf::Model m;

  Builder() {
    m.buffers.emplace_back();
    m.asset.version = "2.0";
    m.asset.generator = "longmotion " LONGMOTION_VERSION;
  }

  int view(const void* data, size_t bytes, int target) {
    std::vector<unsigned char>& b = m.buffers[0].data;
    while (b.size() % 4) b.push_back(0);
    tinygltf::BufferView bv;
    bv.buffer = 0;
    bv.byteOffset = b.size();
    bv.byteLength = bytes;
    bv.target = target;
    const unsigned char* p = static_cast<const unsigned char*>(data);
    b.insert(b.end(), p, p + bytes);
    m.bufferViews.push_back(bv);
    return static_cast<int>(m.bufferViews.size() - 1);
  }

  int accessor(const void* data, size_t bytes, int target, int componentType, int type, size_t count,
               std::vector<double> minV = {}, std::vector<double> maxV = {}) {
    tinygltf::Accessor a;
    a.bufferView = view(data, bytes, target);
    a.byteOffset = 0;
    a.componentType = componentType;
    a.type = type;
    a.count = count;
    a.minValues = std::move(minV);
    a.maxValues = std::move(maxV);
    m.accessors.push_back(a);
    return static_cast<int>(m.accessors.size() - 1);
  }

  // float VECn rows (row-major, n = 3 or 4) with optional min/max
  int floats(const std::vector<float>& v, int n, int target, bool withMinMax) {
    const size_t count = v.size() / size_t(n);
    std::vector<double> lo, hi;
    if (withMinMax && count > 0) {
      lo.assign(size_t(n), 1e300);
      hi.assign(size_t(n), -1e300);
      for (size_t i = 0; i < count; ++i)
        for (size_t k = 0; k < size_t(n); ++k) {
          lo[k] = std::min(lo[k], double(v[i * size_t(n) + k]));
          hi[k] = std::max(hi[k], double(v[i * size_t(n) + k]));
        }
    }
    const int type = n == 1 ? TINYGLTF_TYPE_SCALAR : n == 3 ? TINYGLTF_TYPE_VEC3 : n == 4 ? TINYGLTF_TYPE_VEC4
                                                                                       : TINYGLTF_TYPE_MAT4;
    return accessor(v.data(), v.size() * sizeof(float), target, TINYGLTF_COMPONENT_TYPE_FLOAT, type, count,
                    std::move(lo), std::move(hi));
  }

  int material(const std::string& name, const Eigen::Vector4f& c, bool doubleSided) {
    tinygltf::Material mat;
    mat.name = name;
    mat.pbrMetallicRoughness.baseColorFactor = {c[0], c[1], c[2], c[3]};
    mat.pbrMetallicRoughness.metallicFactor = 0.0;
    mat.pbrMetallicRoughness.roughnessFactor = 0.8;
    mat.doubleSided = doubleSided;
    if (c[3] < 1.0f) mat.alphaMode = "BLEND";
    m.materials.push_back(mat);
    return static_cast<int>(m.materials.size() - 1);
  }

  int node(tinygltf::Node n) {
    m.nodes.push_back(std::move(n));
    return static_cast<int>(m.nodes.size() - 1);
  }
};

[[noreturn]] void fail(const std::string& what, const std::string& reason) {
  throw Error("GLB " + what + ": " + reason);
}

bool finite(const Points& p) { return p.allFinite(); }

void checkFaces(const Faces& f, Eigen::Index n, const std::string& what) {
  if (f.rows() == 0) fail(what, "no faces");
  if (f.minCoeff() < 0 || f.maxCoeff() >= n) fail(what, "a face index is out of range");
}

// Unit normals (area-weighted vertex normals; +Y where a vertex has no area around it).
std::vector<float> unitNormals(const Points& pos, const Faces& faces) {
  Points n = vertexNormals(pos, faces);
  std::vector<float> out(size_t(n.rows()) * 3);
  for (Eigen::Index v = 0; v < n.rows(); ++v) {
    Eigen::Vector3d d = n.row(v).transpose().cast<double>();
    double l = d.norm();
    if (!(l > 1e-12) || !std::isfinite(l)) d = Eigen::Vector3d(0, 1, 0);
    else d /= l;
    for (int k = 0; k < 3; ++k) out[size_t(v) * 3 + size_t(k)] = float(d[k]);
  }
  return out;
}

std::vector<float> flatten(const Points& p) {
  std::vector<float> v(size_t(p.rows()) * 3);
  for (Eigen::Index i = 0; i < p.rows(); ++i)
    for (int k = 0; k < 3; ++k) v[size_t(i) * 3 + size_t(k)] = p(i, k);
  return v;
}

int indices(Builder& b, const Faces& f) {
  std::vector<uint32_t> idx(size_t(f.rows()) * 3);
  for (Eigen::Index i = 0; i < f.rows(); ++i)
    for (int k = 0; k < 3; ++k) idx[size_t(i) * 3 + size_t(k)] = uint32_t(f(i, k));
  return b.accessor(idx.data(), idx.size() * 4, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER,
                    TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, idx.size());
}

// A triangle primitive with positions, unit normals, indices and its material; callers add
// skinning attributes. Returns the primitive (not yet in a mesh).
tinygltf::Primitive trianglePrimitive(Builder& b, const Points& positions, const Faces& faces, const std::string& name,
                                      const Eigen::Vector4f& color, bool doubleSided) {
  tinygltf::Primitive prim;
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  prim.attributes["POSITION"] = b.floats(flatten(positions), 3, TINYGLTF_TARGET_ARRAY_BUFFER, true);
  prim.attributes["NORMAL"] = b.floats(unitNormals(positions, faces), 3, TINYGLTF_TARGET_ARRAY_BUFFER, false);
  prim.indices = indices(b, faces);
  prim.material = b.material(name + "_material", color, doubleSided);
  return prim;
}

// Adds a one-primitive mesh and returns its index.
int addMesh(Builder& b, const std::string& name, tinygltf::Primitive prim) {
  tinygltf::Mesh mesh;
  mesh.name = name;
  mesh.primitives.push_back(std::move(prim));
  b.m.meshes.push_back(mesh);
  return static_cast<int>(b.m.meshes.size() - 1);
}

void addBody(Builder& b, const GlbBody& body, bool prefixNames, std::vector<int>& sceneNodes,
             tinygltf::Animation& anim) {
  const std::string& w = body.name;
  const Eigen::Index V = body.restVertices.rows();
  if (V == 0) fail(w, "body has no vertices");
  if (!finite(body.restVertices) || !body.restJoints.allFinite()) fail(w, "non-finite rest vertices or joints");
  if (body.skinJoints.rows() != V || body.skinWeights.rows() != V)
    fail(w, "skinning data must have one row per vertex (" + std::to_string(V) + ")");
  checkFaces(body.faces, V, w);
  const int F = body.frames();
  if (body.rotations.size() != size_t(F) * kJoints)
    fail(w, "rotations must hold frames x 55 quaternions (" + std::to_string(F) + " frames, " +
                std::to_string(body.rotations.size()) + " rotations)");
  if (F > 0 && !(body.fps > 0 && std::isfinite(body.fps))) fail(w, "fps must be positive");
  if (!finite(body.translations)) fail(w, "non-finite translations");

  // ---- skinning attributes
  std::vector<uint16_t> joints(size_t(V) * 4);
  std::vector<float> weights(size_t(V) * 4);
  for (Eigen::Index v = 0; v < V; ++v) {
    double s = 0;
    for (int k = 0; k < 4; ++k) {
      float wk = body.skinWeights(v, k);
      int jk = body.skinJoints(v, k);
      if (!(wk >= 0) || !std::isfinite(wk)) fail(w, "vertex " + std::to_string(v) + " has a negative or NaN weight");
      if (wk > 0 && (jk < 0 || jk >= kJoints))
        fail(w, "vertex " + std::to_string(v) + " references joint " + std::to_string(jk));
      s += wk;
    }
    if (!(s > 0)) fail(w, "vertex " + std::to_string(v) + " has no skinning weight");
    // merge duplicate joints, zero slots get joint 0
    double ww[4];
    int jj[4];
    int n = 0;
    for (int k = 0; k < 4; ++k) {
      double wk = double(body.skinWeights(v, k)) / s;
      if (wk <= 0) continue;
      int jk = body.skinJoints(v, k);
      int found = -1;
      for (int q = 0; q < n; ++q) if (jj[q] == jk) found = q;
      if (found >= 0) ww[found] += wk;
      else { jj[n] = jk; ww[n] = wk; ++n; }
    }
    float fw[4] = {0, 0, 0, 0};
    int big = 0;
    for (int q = 0; q < n; ++q) {
      fw[q] = float(ww[q]);
      if (ww[q] > ww[big]) big = q;
    }
    double fs = 0;
    for (int q = 0; q < 4; ++q) fs += fw[q];
    fw[big] = float(double(fw[big]) + (1.0 - fs));  // float sum == 1 to the last ulp
    for (int q = 0; q < 4; ++q) {
      joints[size_t(v) * 4 + size_t(q)] = q < n ? uint16_t(jj[q]) : 0;
      weights[size_t(v) * 4 + size_t(q)] = q < n ? fw[q] : 0.0f;
    }
  }

  tinygltf::Primitive prim = trianglePrimitive(b, body.restVertices, body.faces, body.name, body.color, false);
  prim.attributes["JOINTS_0"] = b.accessor(joints.data(), joints.size() * 2, TINYGLTF_TARGET_ARRAY_BUFFER,
                                           TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_VEC4, size_t(V));
  prim.attributes["WEIGHTS_0"] = b.floats(weights, 4, TINYGLTF_TARGET_ARRAY_BUFFER, false);
  const int meshIndex = addMesh(b, body.name, std::move(prim));

  // ---- joint nodes (hierarchy by kJointParents; rest local translation J_i - J_parent)
  const int firstJoint = static_cast<int>(b.m.nodes.size());
  for (int j = 0; j < kJoints; ++j) {
    tinygltf::Node n;
    n.name = prefixNames ? body.name + ":" + kJointNames[j] : std::string(kJointNames[j]);
    Eigen::Vector3f t = body.restJoints.row(j).transpose();
    if (kJointParents[j] >= 0) t -= body.restJoints.row(kJointParents[j]).transpose();
    n.translation = {t.x(), t.y(), t.z()};
    b.node(n);
  }
  for (int j = 1; j < kJoints; ++j) b.m.nodes[size_t(firstJoint + kJointParents[j])].children.push_back(firstJoint + j);

  // ---- skin: inverse bind matrices translate(-J_i), column-major
  std::vector<float> ibm(size_t(kJoints) * 16, 0.0f);
  for (int j = 0; j < kJoints; ++j) {
    float* M = ibm.data() + size_t(j) * 16;
    M[0] = M[5] = M[10] = M[15] = 1.0f;
    M[12] = -body.restJoints(j, 0);
    M[13] = -body.restJoints(j, 1);
    M[14] = -body.restJoints(j, 2);
  }
  tinygltf::Skin skin;
  skin.name = body.name + "_skin";
  skin.inverseBindMatrices = b.accessor(ibm.data(), ibm.size() * 4, 0, TINYGLTF_COMPONENT_TYPE_FLOAT,
                                        TINYGLTF_TYPE_MAT4, size_t(kJoints));
  skin.skeleton = firstJoint;
  for (int j = 0; j < kJoints; ++j) skin.joints.push_back(firstJoint + j);
  b.m.skins.push_back(skin);

  tinygltf::Node meshNode;
  meshNode.name = body.name;
  meshNode.mesh = meshIndex;
  meshNode.skin = static_cast<int>(b.m.skins.size() - 1);
  sceneNodes.push_back(b.node(meshNode));
  sceneNodes.push_back(firstJoint);

  // ---- animation
  if (F == 0) return;
  std::vector<float> times(static_cast<size_t>(F));
  for (int f = 0; f < F; ++f) times[size_t(f)] = float(double(f) / double(body.fps));
  const int input = b.accessor(times.data(), times.size() * 4, 0, TINYGLTF_COMPONENT_TYPE_FLOAT,
                               TINYGLTF_TYPE_SCALAR, size_t(F), {double(times.front())}, {double(times.back())});
  auto channel = [&](int outputAccessor, int nodeIndex, const char* path) {
    tinygltf::AnimationSampler s;
    s.input = input;
    s.output = outputAccessor;
    s.interpolation = "LINEAR";
    anim.samplers.push_back(s);
    tinygltf::AnimationChannel c;
    c.sampler = static_cast<int>(anim.samplers.size() - 1);
    c.target_node = nodeIndex;
    c.target_path = path;
    anim.channels.push_back(c);
  };
  for (int j = 0; j < kJoints; ++j) {
    std::vector<float> q(size_t(F) * 4);
    Eigen::Vector4d prev(0, 0, 0, 1);
    for (int f = 0; f < F; ++f) {
      const Eigen::Quaternionf& qf = body.rotations[size_t(f) * kJoints + size_t(j)];
      Eigen::Vector4d c(qf.x(), qf.y(), qf.z(), qf.w());  // glTF order x, y, z, w
      double l = c.norm();
      if (!(l > 1e-12) || !std::isfinite(l))
        fail(w, "frame " + std::to_string(f) + " joint " + kJointNames[j] + ": invalid quaternion");
      c /= l;
      if (c.dot(prev) < 0) c = -c;  // keep consecutive keys in one hemisphere
      prev = c;
      for (int k = 0; k < 4; ++k) q[size_t(f) * 4 + size_t(k)] = float(c[k]);
    }
    channel(b.floats(q, 4, 0, false), firstJoint + j, "rotation");
  }
  std::vector<float> tr(size_t(F) * 3);
  for (int f = 0; f < F; ++f)
    for (int k = 0; k < 3; ++k) tr[size_t(f) * 3 + size_t(k)] = body.restJoints(0, k) + body.translations(f, k);
  channel(b.floats(tr, 3, 0, false), firstJoint, "translation");
}

void addStatic(Builder& b, const GlbStaticMesh& s, std::vector<int>& sceneNodes) {
  if (s.positions.rows() == 0) fail(s.name, "mesh has no vertices");
  if (!finite(s.positions)) fail(s.name, "non-finite positions");
  checkFaces(s.faces, s.positions.rows(), s.name);
  tinygltf::Node n;
  n.name = s.name;
  n.mesh = addMesh(b, s.name, trianglePrimitive(b, s.positions, s.faces, s.name, s.color, true));
  sceneNodes.push_back(b.node(n));
}

}  // namespace

GlbBody makeGlbBody(const BodyModel& model, const Eigen::Matrix<float, kBetas, 1>& beta,
                    const std::vector<BodyParams>& frames, float fps, const std::string& name) {
  BodyWorkspace ws = makeWorkspace(model);
  shapeBody(model, beta, ws);
  GlbBody g;
  g.name = name;
  g.restVertices = ws.vShaped;
  g.restJoints = ws.restJoints;
  g.faces = model.faces;
  g.skinJoints = model.skinJoints;
  g.skinWeights = model.skinWeights;
  g.fps = fps;
  const int F = static_cast<int>(frames.size());
  g.rotations.reserve(size_t(F) * kJoints);
  g.translations.resize(F, 3);
  for (int f = 0; f < F; ++f) {
    localRotations(model, frames[size_t(f)], ws);
    for (int j = 0; j < kJoints; ++j) g.rotations.push_back(matrixToQuaternion<float>(ws.localR[size_t(j)]));
    g.translations.row(f) = frames[size_t(f)].t.transpose();
  }
  return g;
}

std::string encodeGlb(const GlbContent& content) {
  if (content.bodies.empty() && content.meshes.empty()) throw Error("GLB: nothing to export");
  Builder b;
  std::vector<int> sceneNodes;
  tinygltf::Animation anim;
  anim.name = content.animationName.empty() ? "motion" : content.animationName;
  const bool prefix = content.bodies.size() > 1;
  for (const GlbBody& body : content.bodies) addBody(b, body, prefix, sceneNodes, anim);
  for (const GlbStaticMesh& s : content.meshes) addStatic(b, s, sceneNodes);
  if (!anim.channels.empty()) b.m.animations.push_back(anim);
  while (b.m.buffers[0].data.size() % 4) b.m.buffers[0].data.push_back(0);
  tinygltf::Scene scene;
  scene.name = "scene";
  scene.nodes = sceneNodes;
  b.m.scenes.push_back(scene);
  b.m.defaultScene = 0;
  std::ostringstream os;
  tinygltf::TinyGLTF gltf;
  if (!gltf.WriteGltfSceneToStream(&b.m, os, false, true)) throw Error("GLB: tinygltf failed to write the file");
  return os.str();
}

void writeGlb(const std::string& path, const GlbContent& content) {
  writeFileAtomically(path, encodeGlb(content));
}

}  // namespace lm
