// Scene import: GLB/glTF (tinygltf), OBJ, PLY (ascii + binary little-endian). See scene.h.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>

#include <Eigen/Geometry>
#include <sys/stat.h>

// tinygltf's configuration macros come from CMake (PUBLIC on longmotion_core), so this unit sees
// exactly the TinyGLTF class that core/src/tinygltf_impl.cpp compiles.
#include <tiny_gltf.h>

#include "longmotion/scene.h"
#include "longmotion/portable_math.h"

namespace lm {

namespace {

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string oneLine(std::string s) {
  for (auto& c : s) if (c == '\n' || c == '\r') c = ' ';
  while (!s.empty() && s.back() == ' ') s.pop_back();
  if (s.size() > 200) s = s.substr(0, 200) + "...";
  return s;
}

std::string extensionOf(const std::string& path) {
  auto slash = path.find_last_of("/\\");
  auto dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  return lower(path.substr(dot + 1));
}

std::string stemOf(const std::string& path) {
  auto slash = path.find_last_of("/\\");
  std::string f = slash == std::string::npos ? path : path.substr(slash + 1);
  auto dot = f.find_last_of('.');
  return dot == std::string::npos ? f : f.substr(0, dot);
}

std::string dirOf(const std::string& path) {
  auto slash = path.find_last_of("/\\");
  return slash == std::string::npos ? std::string(".") : path.substr(0, slash);
}

/// Collects triangles per object, converting coordinates on the way.
struct Builder {
  Scene scene;
  ImportOptions opt;
  std::vector<Vec3> verts;
  std::vector<Eigen::Vector3i> tris;
  std::vector<int> triObj;

  Vec3 convert(const Eigen::Vector3d& p) const {
    Eigen::Vector3d q = opt.up == 'z' ? Eigen::Vector3d(p.x(), p.z(), -p.y()) : p;
    return (q * double(opt.scale)).cast<float>();
  }
  /// Converts and appends a vertex; non-finite coordinates (NaN, inf, or beyond the float range
  /// after the scale) and more than kMaxSceneVertices vertices are errors.
  void addVertex(const Eigen::Vector3d& p, const std::string& where) {
    const Vec3 v = convert(p);
    if (!v.allFinite()) throw Error(where + " is not finite");
    if (verts.size() >= opt.maxVertices)
      throw Error(scene.source + ": more than " + std::to_string(opt.maxVertices) + " vertices (the scene limit)");
    verts.push_back(v);
  }
  int beginObject(const std::string& name, float heading) {
    SceneObject o;
    o.name = name;
    o.category = guessCategory(name);
    o.headingDeg = heading;
    scene.objects.push_back(o);
    return int(scene.objects.size()) - 1;
  }
  void addTri(int a, int b, int c, int obj) {
    if (a == b || b == c || a == c) return;
    const Vec3 n = (verts[b] - verts[a]).cross(verts[c] - verts[a]);
    if (!(n.squaredNorm() > 1e-20f)) return;  // degenerate or NaN
    if (tris.size() >= opt.maxTriangles)
      throw Error(scene.source + ": more than " + std::to_string(opt.maxTriangles) + " triangles (the scene limit)");
    tris.emplace_back(a, b, c);
    triObj.push_back(obj);
  }
  Scene finish(const std::string& source) {
    scene.source = source;
    // Order faces by object (stable), drop objects without triangles.
    std::vector<int> order(tris.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = int(i);
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return triObj[a] < triObj[b]; });
    std::vector<int> remap(scene.objects.size(), -1);
    std::vector<SceneObject> objs;
    for (int t : order) {
      int o = triObj[t];
      if (remap[o] < 0) { remap[o] = int(objs.size()); objs.push_back(scene.objects[o]); objs.back().triangleCount = 0; }
    }
    // Compact vertices to those used.
    std::vector<int> vmap(verts.size(), -1);
    int nv = 0;
    for (auto& t : tris) for (int c = 0; c < 3; ++c) if (vmap[t[c]] < 0) vmap[t[c]] = nv++;
    scene.vertices.resize(nv, 3);
    for (size_t v = 0; v < verts.size(); ++v) if (vmap[v] >= 0) scene.vertices.row(vmap[v]) = verts[v].transpose();
    scene.faces.resize(Eigen::Index(tris.size()), 3);
    scene.faceObject.resize(tris.size());
    for (size_t i = 0; i < order.size(); ++i) {
      const auto& t = tris[order[i]];
      for (int c = 0; c < 3; ++c) scene.faces(Eigen::Index(i), c) = vmap[t[c]];
      int o = remap[triObj[order[i]]];
      scene.faceObject[i] = o;
      if (objs[o].triangleCount == 0) objs[o].firstTriangle = int(i);
      objs[o].triangleCount++;
    }
    scene.objects = std::move(objs);
    if (scene.faces.rows() == 0) throw Error(source + ": the scene has no triangles");
    scene.updateObjectBounds();
    Vec3 lo, hi;
    scene.bounds(lo, hi);
    for (auto& o : scene.objects) detectAffordances(scene, o, lo.y());
    return std::move(scene);
  }
};

// ------------------------------------------------------------------ glTF

bool ignoreImage(tinygltf::Image*, const int, std::string*, std::string*, int, int,
                 const unsigned char*, int, void*) {
  return true;
}
// External buffers (.gltf next to .bin files): regular files only (not /dev/zero, a FIFO or a
// directory) of at most kMaxSceneFileBytes.
bool isRegularFile(const std::string& p) {
  struct stat st;
  return ::stat(p.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}
bool fsExists(const std::string& p, void*) { return isRegularFile(p); }
std::string fsExpand(const std::string& p, void*) { return p; }
bool fsRead(std::vector<unsigned char>* out, std::string* err, const std::string& p, void*) {
  if (!isRegularFile(p)) { if (err) *err += "cannot open " + p + " (not a regular file)"; return false; }
  std::ifstream f(p, std::ios::binary);
  if (!f) { if (err) *err += "cannot open " + p; return false; }
  f.seekg(0, std::ios::end);
  const std::streamoff size = f.tellg();
  if (size < 0 || size > std::streamoff(kMaxSceneFileBytes)) {
    if (err) *err += p + " is larger than " + std::to_string(kMaxSceneFileBytes >> 20) + " MiB";
    return false;
  }
  f.seekg(0);
  out->resize(size_t(size));
  if (size > 0 && !f.read(reinterpret_cast<char*>(out->data()), size)) { if (err) *err += "cannot read " + p; return false; }
  return true;
}
bool fsWrite(std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
  if (err) *err += "writing is disabled";
  return false;
}

Eigen::Matrix4d nodeMatrix(const tinygltf::Node& n) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  if (n.matrix.size() == 16) {
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) m(r, c) = n.matrix[size_t(c * 4 + r)];
    return m;
  }
  Eigen::Affine3d a = Eigen::Affine3d::Identity();
  if (n.translation.size() == 3) a.translate(Eigen::Vector3d(n.translation[0], n.translation[1], n.translation[2]));
  if (n.rotation.size() == 4)
    a.rotate(Eigen::Quaterniond(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2]).normalized());
  if (n.scale.size() == 3) a.scale(Eigen::Vector3d(n.scale[0], n.scale[1], n.scale[2]));
  return a.matrix();
}

struct AccessorView {
  const unsigned char* data = nullptr;
  size_t stride = 0, count = 0;
  int componentType = 0, comps = 0;
};

AccessorView viewOf(const tinygltf::Model& m, int accessorIndex, const std::string& src) {
  if (accessorIndex < 0 || accessorIndex >= int(m.accessors.size()))
    throw Error(src + ": accessor " + std::to_string(accessorIndex) + " does not exist");
  const auto& acc = m.accessors[size_t(accessorIndex)];
  if (acc.sparse.isSparse) throw Error(src + ": sparse accessors are not supported");
  if (acc.bufferView < 0 || acc.bufferView >= int(m.bufferViews.size()))
    throw Error(src + ": accessor " + std::to_string(accessorIndex) + " has no valid bufferView");
  const auto& bv = m.bufferViews[size_t(acc.bufferView)];
  if (bv.buffer < 0 || bv.buffer >= int(m.buffers.size()))
    throw Error(src + ": bufferView " + std::to_string(acc.bufferView) + " has no valid buffer");
  const auto& buf = m.buffers[size_t(bv.buffer)];
  AccessorView v;
  v.componentType = acc.componentType;
  v.comps = tinygltf::GetNumComponentsInType(uint32_t(acc.type));
  int csize = tinygltf::GetComponentSizeInBytes(uint32_t(acc.componentType));
  if (v.comps <= 0 || csize <= 0) throw Error(src + ": accessor " + std::to_string(accessorIndex) + " has an invalid type");
  size_t elem = size_t(v.comps) * size_t(csize);
  v.stride = bv.byteStride ? bv.byteStride : elem;
  v.count = acc.count;
  size_t need = acc.count == 0 ? 0 : acc.byteOffset + v.stride * (acc.count - 1) + elem;
  if (bv.byteOffset + bv.byteLength > buf.data.size() || need > bv.byteLength)
    throw Error(src + ": accessor " + std::to_string(accessorIndex) + " reads past its buffer (truncated file?)");
  v.data = buf.data.data() + bv.byteOffset + acc.byteOffset;
  return v;
}

uint32_t readIndex(const AccessorView& v, size_t i) {
  const unsigned char* p = v.data + v.stride * i;
  switch (v.componentType) {
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return *p;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: { uint16_t x; std::memcpy(&x, p, 2); return x; }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: { uint32_t x; std::memcpy(&x, p, 4); return x; }
    default: return 0xffffffffu;
  }
}

void addGltfNode(const tinygltf::Model& m, int nodeIndex, const Eigen::Matrix4d& parent, int obj,
                 Builder& b, const std::string& src, int depth) {
  if (nodeIndex < 0 || nodeIndex >= int(m.nodes.size())) throw Error(src + ": node " + std::to_string(nodeIndex) + " does not exist");
  if (depth > 64) throw Error(src + ": node hierarchy deeper than 64 (cycle?)");
  const auto& node = m.nodes[size_t(nodeIndex)];
  Eigen::Matrix4d world = parent * nodeMatrix(node);
  if (node.mesh >= 0) {
    if (node.mesh >= int(m.meshes.size())) throw Error(src + ": mesh " + std::to_string(node.mesh) + " does not exist");
    for (const auto& prim : m.meshes[size_t(node.mesh)].primitives) {
      int mode = prim.mode < 0 ? TINYGLTF_MODE_TRIANGLES : prim.mode;
      if (mode != TINYGLTF_MODE_TRIANGLES && mode != TINYGLTF_MODE_TRIANGLE_STRIP && mode != TINYGLTF_MODE_TRIANGLE_FAN)
        continue;  // points / lines
      auto it = prim.attributes.find("POSITION");
      if (it == prim.attributes.end()) continue;
      AccessorView pv = viewOf(m, it->second, src);
      if (pv.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT || pv.comps != 3)
        throw Error(src + ": POSITION must be float VEC3 (quantized positions are not supported)");
      int base = int(b.verts.size());
      if (pv.count > b.opt.maxVertices - std::min(b.opt.maxVertices, b.verts.size()))
        throw Error(src + ": more than " + std::to_string(b.opt.maxVertices) + " vertices (the scene limit)");
      for (size_t i = 0; i < pv.count; ++i) {
        float xyz[3];
        std::memcpy(xyz, pv.data + pv.stride * i, 12);
        Eigen::Vector4d h(xyz[0], xyz[1], xyz[2], 1.0);
        Eigen::Vector4d w = world * h;
        b.addVertex(w.head<3>(), src + ": accessor " + std::to_string(it->second) + " vertex " + std::to_string(i) +
                                     " (node " + std::to_string(nodeIndex) + ")");
      }
      std::vector<uint32_t> idx;
      if (prim.indices >= 0) {
        AccessorView iv = viewOf(m, prim.indices, src);
        if (iv.comps != 1) throw Error(src + ": indices accessor must be SCALAR");
        idx.resize(iv.count);
        for (size_t i = 0; i < iv.count; ++i) {
          idx[i] = readIndex(iv, i);
          if (idx[i] >= pv.count)
            throw Error(src + ": index " + std::to_string(idx[i]) + " out of range (" + std::to_string(pv.count) + " vertices)");
        }
      } else {
        idx.resize(pv.count);
        for (size_t i = 0; i < pv.count; ++i) idx[i] = uint32_t(i);
      }
      // Flip winding if the transform mirrors.
      bool flip = world.topLeftCorner<3, 3>().determinant() < 0;
      auto add = [&](uint32_t a, uint32_t c1, uint32_t c2) {
        if (flip) std::swap(c1, c2);
        b.addTri(base + int(a), base + int(c1), base + int(c2), obj);
      };
      if (mode == TINYGLTF_MODE_TRIANGLES) {
        for (size_t i = 0; i + 2 < idx.size(); i += 3) add(idx[i], idx[i + 1], idx[i + 2]);
      } else if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
        for (size_t i = 0; i + 2 < idx.size(); ++i)
          (i % 2 == 0) ? add(idx[i], idx[i + 1], idx[i + 2]) : add(idx[i + 1], idx[i], idx[i + 2]);
      } else {
        for (size_t i = 1; i + 1 < idx.size(); ++i) add(idx[0], idx[i], idx[i + 1]);
      }
    }
  }
  for (int c : node.children) addGltfNode(m, c, world, obj, b, src, depth + 1);
}

Scene loadGltf(const std::string& bytes, const std::string& src, bool binary, const ImportOptions& opt) {
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&ignoreImage, nullptr);
  tinygltf::FsCallbacks fs{&fsExists, &fsExpand, &fsRead, &fsWrite, nullptr};
  loader.SetFsCallbacks(fs);
  tinygltf::Model model;
  std::string err, warn;
  bool ok;
  if (binary) {
    if (bytes.size() < 20 || bytes.compare(0, 4, "glTF") != 0) throw Error(src + ": not a GLB file (bad magic or too short)");
    uint32_t declared;
    std::memcpy(&declared, bytes.data() + 8, 4);
    if (declared > bytes.size())
      throw Error(src + ": truncated GLB (header says " + std::to_string(declared) + " bytes, file has " + std::to_string(bytes.size()) + ")");
    ok = loader.LoadBinaryFromMemory(&model, &err, &warn, reinterpret_cast<const unsigned char*>(bytes.data()),
                                     unsigned(bytes.size()), dirOf(src));
  } else {
    ok = loader.LoadASCIIFromString(&model, &err, &warn, bytes.data(), unsigned(bytes.size()), dirOf(src));
  }
  if (!ok) throw Error(src + ": invalid glTF: " + oneLine(err.empty() ? "parse failed" : err));
  Builder b;
  b.opt = opt;
  b.scene.source = src;
  std::vector<int> roots;
  if (!model.scenes.empty()) {
    int s = model.defaultScene >= 0 && model.defaultScene < int(model.scenes.size()) ? model.defaultScene : 0;
    roots = model.scenes[size_t(s)].nodes;
  } else {
    std::vector<char> isChild(model.nodes.size(), 0);
    for (auto& n : model.nodes) for (int c : n.children) if (c >= 0 && c < int(isChild.size())) isChild[size_t(c)] = 1;
    for (size_t i = 0; i < model.nodes.size(); ++i) if (!isChild[i]) roots.push_back(int(i));
  }
  for (int r : roots) {
    if (r < 0 || r >= int(model.nodes.size())) throw Error(src + ": scene refers to missing node " + std::to_string(r));
    const auto& node = model.nodes[size_t(r)];
    Eigen::Matrix4d mtx = nodeMatrix(node);
    // Heading: where the node's +Z points (after the up conversion), projected on the floor.
    Eigen::Vector3d z = mtx.topLeftCorner<3, 3>() * Eigen::Vector3d(0, 0, 1);
    if (opt.up == 'z') z = Eigen::Vector3d(z.x(), z.z(), -z.y());
    float heading = std::hypot(z.x(), z.z()) > 1e-9 ? float(pm::atan2(z.x(), z.z()) * 180.0 / M_PI) : 0.0f;
    std::string name = node.name.empty() ? "node" + std::to_string(r) : node.name;
    int obj = b.beginObject(name, heading);
    addGltfNode(model, r, Eigen::Matrix4d::Identity(), obj, b, src, 0);
  }
  return b.finish(src);
}

// ------------------------------------------------------------------ OBJ

Scene loadObj(const std::string& bytes, const std::string& src, const ImportOptions& opt) {
  Builder b;
  b.opt = opt;
  b.scene.source = src;
  int obj = -1;
  int objFaces = 0;
  std::vector<int> poly;
  size_t pos = 0, lineNo = 0;
  while (pos < bytes.size()) {
    size_t end = bytes.find('\n', pos);
    if (end == std::string::npos) end = bytes.size();
    ++lineNo;
    const char* s = bytes.data() + pos;
    const char* e = bytes.data() + end;
    pos = end + 1;
    while (s < e && (*s == ' ' || *s == '\t')) ++s;
    if (s >= e || *s == '#') continue;
    auto err = [&](const std::string& why) { return Error(src + ": line " + std::to_string(lineNo) + ": " + why); };
    if (s[0] == 'v' && s + 1 < e && (s[1] == ' ' || s[1] == '\t')) {
      double v[3];
      const char* p = s + 2;
      for (int c = 0; c < 3; ++c) {
        char* q = nullptr;
        v[c] = std::strtod(p, &q);
        if (q == p || q > e) throw err("bad vertex");
        p = q;
      }
      b.addVertex(Eigen::Vector3d(v[0], v[1], v[2]), src + ": line " + std::to_string(lineNo) + ": vertex");
    } else if (s[0] == 'f' && s + 1 < e && (s[1] == ' ' || s[1] == '\t')) {
      if (obj < 0) { obj = b.beginObject(stemOf(src), 0); objFaces = 0; }
      poly.clear();
      const char* p = s + 2;
      while (p < e) {
        while (p < e && (*p == ' ' || *p == '\t' || *p == '\r')) ++p;
        if (p >= e) break;
        char* q = nullptr;
        long idx = std::strtol(p, &q, 10);
        if (q == p) throw err("bad face index");
        long nv = long(b.verts.size());
        long r = idx > 0 ? idx - 1 : nv + idx;
        if (idx == 0 || r < 0 || r >= nv)
          throw err("face index " + std::to_string(idx) + " out of range (" + std::to_string(nv) + " vertices so far)");
        poly.push_back(int(r));
        p = q;
        while (p < e && *p != ' ' && *p != '\t' && *p != '\r') ++p;  // skip /vt/vn
      }
      if (poly.size() < 3) throw err("face with fewer than 3 vertices");
      for (size_t i = 1; i + 1 < poly.size(); ++i) b.addTri(poly[0], poly[i], poly[i + 1], obj);
      ++objFaces;
    } else if ((s[0] == 'o' || s[0] == 'g') && s + 1 < e && (s[1] == ' ' || s[1] == '\t')) {
      std::string name(s + 2, e);
      while (!name.empty() && (name.back() == '\r' || name.back() == ' ')) name.pop_back();
      if (name.empty()) name = stemOf(src);
      if (obj >= 0 && objFaces == 0) {
        b.scene.objects[size_t(obj)].name = name;
        b.scene.objects[size_t(obj)].category = guessCategory(name);
      } else {
        obj = b.beginObject(name, 0);
        objFaces = 0;
      }
    }
  }
  return b.finish(src);
}

// ------------------------------------------------------------------ PLY

enum class PlyType { I8, U8, I16, U16, I32, U32, F32, F64, Bad };
PlyType plyType(const std::string& t) {
  if (t == "char" || t == "int8") return PlyType::I8;
  if (t == "uchar" || t == "uint8") return PlyType::U8;
  if (t == "short" || t == "int16") return PlyType::I16;
  if (t == "ushort" || t == "uint16") return PlyType::U16;
  if (t == "int" || t == "int32") return PlyType::I32;
  if (t == "uint" || t == "uint32") return PlyType::U32;
  if (t == "float" || t == "float32") return PlyType::F32;
  if (t == "double" || t == "float64") return PlyType::F64;
  return PlyType::Bad;
}
size_t plySize(PlyType t) {
  switch (t) {
    case PlyType::I8: case PlyType::U8: return 1;
    case PlyType::I16: case PlyType::U16: return 2;
    case PlyType::I32: case PlyType::U32: case PlyType::F32: return 4;
    case PlyType::F64: return 8;
    default: return 0;
  }
}
double plyRead(PlyType t, const unsigned char* p) {
  switch (t) {
    case PlyType::I8: return double(int8_t(*p));
    case PlyType::U8: return double(*p);
    case PlyType::I16: { int16_t x; std::memcpy(&x, p, 2); return x; }
    case PlyType::U16: { uint16_t x; std::memcpy(&x, p, 2); return x; }
    case PlyType::I32: { int32_t x; std::memcpy(&x, p, 4); return x; }
    case PlyType::U32: { uint32_t x; std::memcpy(&x, p, 4); return x; }
    case PlyType::F32: { float x; std::memcpy(&x, p, 4); return x; }
    case PlyType::F64: { double x; std::memcpy(&x, p, 8); return x; }
    default: return 0;
  }
}

// A value from the file for an error message: integers as such, anything else (7e124, nan) as %g
// (a cast of 7e124 to long long is undefined behaviour: fuzz_ply).
std::string plyNumber(double v) {
  char buf[32];
  if (std::fabs(v) < 1e15 && v == std::floor(v)) std::snprintf(buf, sizeof buf, "%lld", static_cast<long long>(v));
  else std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

struct PlyProp {
  std::string name;
  bool list = false;
  PlyType countType = PlyType::Bad, type = PlyType::Bad;
};
struct PlyElement {
  std::string name;
  size_t count = 0;
  std::vector<PlyProp> props;
};

Scene loadPly(const std::string& bytes, const std::string& src, const ImportOptions& opt) {
  if (bytes.compare(0, 3, "ply") != 0) throw Error(src + ": not a PLY file (missing 'ply' magic)");
  size_t hdrEnd = bytes.find("end_header");
  if (hdrEnd == std::string::npos || hdrEnd > (1u << 20)) throw Error(src + ": PLY header has no end_header");
  size_t bodyStart = bytes.find('\n', hdrEnd);
  if (bodyStart == std::string::npos) throw Error(src + ": PLY file ends after its header");
  ++bodyStart;
  std::istringstream hs(bytes.substr(0, hdrEnd));
  std::string line, format;
  std::vector<PlyElement> elems;
  while (std::getline(hs, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ls(line);
    std::string kw;
    ls >> kw;
    if (kw == "format") {
      ls >> format;
    } else if (kw == "element") {
      PlyElement e;
      long long c = -1;
      ls >> e.name >> c;
      if (c < 0 || c > (1ll << 31)) throw Error(src + ": PLY element '" + e.name + "' has a bad count");
      e.count = size_t(c);
      elems.push_back(e);
    } else if (kw == "property") {
      if (elems.empty()) throw Error(src + ": PLY property before any element");
      PlyProp p;
      std::string t;
      ls >> t;
      if (t == "list") {
        std::string ct, it;
        ls >> ct >> it >> p.name;
        p.list = true;
        p.countType = plyType(ct);
        p.type = plyType(it);
        if (p.countType == PlyType::Bad || p.type == PlyType::Bad) throw Error(src + ": PLY list property '" + p.name + "' has an unknown type");
      } else {
        ls >> p.name;
        p.type = plyType(t);
        if (p.type == PlyType::Bad) throw Error(src + ": PLY property '" + p.name + "' has unknown type '" + t + "'");
      }
      elems.back().props.push_back(p);
    }
  }
  bool ascii = format == "ascii";
  if (!ascii && format != "binary_little_endian")
    throw Error(src + ": PLY format '" + format + "' is not supported (ascii or binary_little_endian)");
  Builder b;
  b.opt = opt;
  b.scene.source = src;
  int obj = b.beginObject(stemOf(src), 0);
  const unsigned char* data = reinterpret_cast<const unsigned char*>(bytes.data());
  size_t pos = bodyStart;
  const size_t n = bytes.size();
  // ASCII token reader.
  auto nextToken = [&](double& out) {
    while (pos < n && std::isspace(static_cast<unsigned char>(bytes[pos]))) ++pos;
    if (pos >= n) throw Error(src + ": PLY data ends early (truncated file?)");
    char* q = nullptr;
    out = std::strtod(bytes.c_str() + pos, &q);
    if (q == bytes.c_str() + pos) throw Error(src + ": PLY data has a non-numeric value");
    pos = size_t(q - bytes.c_str());
  };
  auto readValue = [&](PlyType t) -> double {
    if (ascii) { double v; nextToken(v); return v; }
    size_t sz = plySize(t);
    if (pos + sz > n) throw Error(src + ": PLY data ends early (truncated file?)");
    double v = plyRead(t, data + pos);
    pos += sz;
    return v;
  };
  size_t vertexCount = 0;
  bool haveVerts = false;
  std::vector<int> poly;
  for (const auto& e : elems) {
    if (e.name == "vertex") {
      int ix = -1, iy = -1, iz = -1;
      for (size_t k = 0; k < e.props.size(); ++k) {
        if (e.props[k].list) continue;
        if (e.props[k].name == "x") ix = int(k);
        if (e.props[k].name == "y") iy = int(k);
        if (e.props[k].name == "z") iz = int(k);
      }
      if (ix < 0 || iy < 0 || iz < 0) throw Error(src + ": PLY vertex element lacks x, y or z");
      std::vector<double> vals(e.props.size());
      for (size_t i = 0; i < e.count; ++i) {
        for (size_t k = 0; k < e.props.size(); ++k) {
          if (e.props[k].list) {
            const double cd = readValue(e.props[k].countType);
            if (!(cd >= 0 && cd <= 1e6)) throw Error(src + ": PLY list with bad length");
            const size_t c = size_t(cd);
            for (size_t j = 0; j < c; ++j) readValue(e.props[k].type);
          } else {
            vals[k] = readValue(e.props[k].type);
          }
        }
        Eigen::Vector3d v(vals[size_t(ix)], vals[size_t(iy)], vals[size_t(iz)]);
        b.addVertex(v, src + ": PLY vertex " + std::to_string(i));
      }
      vertexCount = e.count;
      haveVerts = true;
    } else {
      int li = -1;
      if (e.name == "face")
        for (size_t k = 0; k < e.props.size(); ++k)
          if (e.props[k].list && (e.props[k].name == "vertex_indices" || e.props[k].name == "vertex_index")) li = int(k);
      if (e.name == "face" && li < 0) throw Error(src + ": PLY face element has no vertex_indices list");
      if (e.name == "face" && !haveVerts) throw Error(src + ": PLY faces come before vertices");
      if (e.props.empty()) continue;  // nothing to read (a count of 2^31 must not spin)
      for (size_t i = 0; i < e.count; ++i) {
        for (size_t k = 0; k < e.props.size(); ++k) {
          if (!e.props[k].list) { readValue(e.props[k].type); continue; }
          double cd = readValue(e.props[k].countType);
          if (!(cd >= 0 && cd <= 1e6)) throw Error(src + ": PLY list with bad length");
          size_t c = size_t(cd);
          if (int(k) != li) { for (size_t j = 0; j < c; ++j) readValue(e.props[k].type); continue; }
          poly.clear();
          for (size_t j = 0; j < c; ++j) {
            double v = readValue(e.props[k].type);
            if (v < 0 || v >= double(vertexCount) || v != std::floor(v))
              throw Error(src + ": PLY face " + std::to_string(i) + " has vertex index " + plyNumber(v) + " out of range (" +
                          std::to_string(vertexCount) + " vertices)");
            poly.push_back(int(v));
          }
          if (poly.size() < 3) throw Error(src + ": PLY face " + std::to_string(i) + " has fewer than 3 vertices");
          for (size_t j = 1; j + 1 < poly.size(); ++j) b.addTri(poly[0], poly[j], poly[j + 1], obj);
        }
      }
    }
  }
  return b.finish(src);
}

}  // namespace

// ------------------------------------------------------------------ public

void Scene::bounds(Vec3& lo, Vec3& hi) const {
  if (faces.rows() == 0) { lo.setZero(); hi.setZero(); return; }
  lo = Vec3::Constant(std::numeric_limits<float>::max());
  hi = -lo;
  for (Eigen::Index f = 0; f < faces.rows(); ++f)
    for (int c = 0; c < 3; ++c) {
      Vec3 v = vertices.row(faces(f, c)).transpose();
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
    }
}

void Scene::updateObjectBounds() {
  for (auto& o : objects) {
    Vec3 lo = Vec3::Constant(std::numeric_limits<float>::max()), hi = -lo;
    for (int f = o.firstTriangle; f < o.firstTriangle + o.triangleCount; ++f)
      for (int c = 0; c < 3; ++c) {
        Vec3 v = vertices.row(faces(f, c)).transpose();
        lo = lo.cwiseMin(v);
        hi = hi.cwiseMax(v);
      }
    if (o.triangleCount == 0) lo = hi = Vec3::Zero();
    o.boundsMin = lo;
    o.boundsMax = hi;
  }
}

void Scene::append(const Scene& other) {
  const Eigen::Index v0 = vertices.rows(), f0 = faces.rows();
  const int o0 = int(objects.size());
  vertices.conservativeResize(v0 + other.vertices.rows(), 3);
  vertices.bottomRows(other.vertices.rows()) = other.vertices;
  faces.conservativeResize(f0 + other.faces.rows(), 3);
  faces.bottomRows(other.faces.rows()) = other.faces.array() + int(v0);
  for (int o : other.faceObject) faceObject.push_back(o + o0);
  for (auto o : other.objects) {
    o.firstTriangle += int(f0);
    objects.push_back(o);
  }
}

std::string guessCategory(const std::string& name) {
  const std::string n = lower(name);
  static const std::vector<std::pair<const char*, const char*>> keys = {
      {"cabinet", "cabinet"}, {"nightstand", "cabinet"}, {"bookcase", "bookcase"}, {"bookshel", "bookcase"},
      {"shelf", "bookcase"},  {"sofa", "sofa"},          {"couch", "sofa"},        {"ottoman", "ottoman"},
      {"bench", "bench"},     {"stool", "stool"},        {"armchair", "chair"},    {"chair", "chair"},
      {"seat", "chair"},      {"toilet", "toilet"},      {"mattress", "bed"},      {"bed", "bed"},
      {"table", "table"},     {"desk", "table"},         {"wall", "wall"},         {"floor", "floor"},
      {"ceiling", "ceiling"}, {"door", "door"},          {"window", "window"},     {"curtain", "curtain"},
      {"lamp", "lamp"},       {"living_room", "room"},   {"room", "room"},         {"shell", "room"},
  };
  for (auto& k : keys) if (n.find(k.first) != std::string::npos) return k.second;
  return "";
}

void detectAffordances(const Scene& scene, SceneObject& obj, float floorY) {
  const std::string& c = obj.category;
  const bool bed = c == "bed";
  const bool seat = c == "chair" || c == "sofa" || c == "bench" || c == "stool" || c == "ottoman" || c == "toilet";
  obj.affordances.clear();
  if ((!bed && !seat) || obj.triangleCount == 0) return;
  const float lo = floorY + (bed ? 0.20f : 0.25f), hi = floorY + (bed ? 0.90f : c == "stool" ? 0.95f : 0.75f);
  const float h = obj.headingDeg * float(M_PI) / 180.0f;
  const float ch = pm::cos(h), sh = pm::sin(h);
  // Local frame: local z = facing (sin h, cos h), local x = (cos h, −sin h).
  auto toLocal = [&](const Vec3& v) { return Eigen::Vector2f(v.x() * ch - v.z() * sh, v.x() * sh + v.z() * ch); };
  Eigen::Vector2f lmin(1e9f, 1e9f), lmax(-1e9f, -1e9f);
  for (int f = obj.firstTriangle; f < obj.firstTriangle + obj.triangleCount; ++f)
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector2f l = toLocal(scene.vertices.row(scene.faces(f, k)).transpose());
      lmin = lmin.cwiseMin(l);
      lmax = lmax.cwiseMax(l);
    }
  // Top surface per 3 cm cell (local x-z): the highest upward-facing point. Triangles larger than a
  // cell are sampled on a barycentric lattice.
  const float cell = 0.03f;
  // No seat or bed is 50 m across; a larger (or non-finite) extent would make a grid that
  // exhausts memory (fuzzing found 10^24 m chairs).
  if (!(lmax.x() - lmin.x() <= 50.0f && lmax.y() - lmin.y() <= 50.0f)) return;
  const int nx = std::max(1, int(std::ceil((lmax.x() - lmin.x()) / cell))), nz = std::max(1, int(std::ceil((lmax.y() - lmin.y()) / cell)));
  std::vector<float> top(size_t(nx) * size_t(nz), -1e9f);
  for (int f = obj.firstTriangle; f < obj.firstTriangle + obj.triangleCount; ++f) {
    const Vec3 p0 = scene.vertices.row(scene.faces(f, 0)).transpose();
    const Vec3 p1 = scene.vertices.row(scene.faces(f, 1)).transpose();
    const Vec3 p2 = scene.vertices.row(scene.faces(f, 2)).transpose();
    const Vec3 n = (p1 - p0).cross(p2 - p0);
    const float area2 = n.norm();
    if (!(area2 > 0) || n.y() / area2 < 0.7f) continue;
    const int m = std::min(64, std::max(1, int(std::ceil(std::sqrt(0.5f * area2) / (0.5f * cell)))));
    for (int i = 0; i <= m; ++i)
      for (int j = 0; i + j <= m; ++j) {
        const float u = (float(i) + (i + j < m ? 1.0f / 3 : 0)) / float(m), v = (float(j) + (i + j < m ? 1.0f / 3 : 0)) / float(m);
        if (u + v > 1.0f) continue;
        const Vec3 q = p0 + u * (p1 - p0) + v * (p2 - p0);
        const Eigen::Vector2f l = toLocal(q);
        const int ci = std::clamp(int((l.x() - lmin.x()) / cell), 0, nx - 1), ck = std::clamp(int((l.y() - lmin.y()) / cell), 0, nz - 1);
        float& t = top[size_t(ci) + size_t(nx) * size_t(ck)];
        t = std::max(t, q.y());
      }
  }
  // Histogram of exposed top area by height (2 cm bins), best 3-bin window.
  const float bin = 0.02f;
  const int nb = int(std::ceil((hi - lo) / bin));
  std::vector<double> area(size_t(nb), 0.0);
  for (float t : top)
    if (t >= lo && t < hi) area[size_t(std::min(nb - 1, int((t - lo) / bin)))] += double(cell) * cell;
  int best = -1;
  double bestA = 0;
  for (int i = 0; i < nb; ++i) {
    const double w = area[size_t(i)] + (i > 0 ? area[size_t(i - 1)] : 0) + (i + 1 < nb ? area[size_t(i + 1)] : 0);
    if (w > bestA + 1e-12) { bestA = w; best = i; }
  }
  if (best < 0 || bestA < 0.01) return;  // < 100 cm² of exposed horizontal surface
  const float y0 = lo + (float(best) - 1.0f) * bin, y1 = lo + (float(best) + 2.0f) * bin;
  float xmin = 1e9f, xmax = -1e9f, zmin = 1e9f, zmax = -1e9f;
  double ysum = 0, cnt = 0;
  for (int k = 0; k < nz; ++k)
    for (int i = 0; i < nx; ++i) {
      const float t = top[size_t(i) + size_t(nx) * size_t(k)];
      if (t < y0 || t >= y1) continue;
      xmin = std::min(xmin, lmin.x() + float(i) * cell); xmax = std::max(xmax, lmin.x() + float(i + 1) * cell);
      zmin = std::min(zmin, lmin.y() + float(k) * cell); zmax = std::max(zmax, lmin.y() + float(k + 1) * cell);
      ysum += t;
      cnt += 1;
    }
  Affordance af;
  af.kind = bed ? Affordance::Kind::BedTop : Affordance::Kind::Seat;
  xmin = std::max(xmin, lmin.x()); xmax = std::min(xmax, lmax.x());
  zmin = std::max(zmin, lmin.y()); zmax = std::min(zmax, lmax.y());
  const float cx = 0.5f * (xmin + xmax), cz = 0.5f * (zmin + zmax);
  af.center = Vec3(cx * ch + cz * sh, float(ysum / cnt), -cx * sh + cz * ch);
  af.halfWidth = 0.5f * (xmax - xmin);
  af.halfDepth = 0.5f * (zmax - zmin);
  af.headingDeg = obj.headingDeg;
  obj.affordances.push_back(af);
}

Scene loadSceneFromMemory(const std::string& bytes, const std::string& name, const ImportOptions& opt) {
  if (opt.up != 'y' && opt.up != 'z') throw Error(name + ": --up must be y or z");
  if (!(opt.scale > 0) || !std::isfinite(opt.scale)) throw Error(name + ": scale must be a positive number");
  const std::string ext = extensionOf(name);
  if (bytes.empty()) throw Error(name + ": empty file");
  if (bytes.size() > kMaxSceneFileBytes)
    throw Error(name + ": larger than " + std::to_string(kMaxSceneFileBytes >> 20) + " MiB (the scene file limit)");
  if (ext == "glb") return loadGltf(bytes, name, true, opt);
  if (ext == "gltf") return loadGltf(bytes, name, false, opt);
  if (ext == "obj") return loadObj(bytes, name, opt);
  if (ext == "ply") return loadPly(bytes, name, opt);
  throw Error(name + ": unknown scene format '." + ext + "' (use .glb, .gltf, .obj or .ply)");
}

Scene loadScene(const std::string& path, const ImportOptions& opt) {
  if (!isRegularFile(path)) {
    struct stat st;
    if (::stat(path.c_str(), &st) == 0) throw Error(path + ": not a regular file");
    throw Error(path + ": cannot open file");
  }
  std::ifstream f(path, std::ios::binary);
  if (!f) throw Error(path + ": cannot open file");
  f.seekg(0, std::ios::end);
  const std::streamoff size = f.tellg();
  if (size < 0) throw Error(path + ": cannot read file");
  if (size > std::streamoff(kMaxSceneFileBytes))
    throw Error(path + ": larger than " + std::to_string(kMaxSceneFileBytes >> 20) + " MiB (the scene file limit)");
  f.seekg(0);
  std::string bytes(size_t(size), '\0');
  if (size > 0 && !f.read(bytes.data(), size)) throw Error(path + ": cannot read file");
  return loadSceneFromMemory(bytes, path, opt);
}

}  // namespace lm
