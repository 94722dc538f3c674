// Seed corpora for the fuzz targets, made by our own writers (nothing from ../shared):
//   glb   — encodeGlb of a box and of a generated room (parametric furniture, seed 3)
//   gltf  — the box GLB rewritten by tinygltf as .gltf JSON with an embedded base64 buffer
//   obj / ply — the box and the room written as OBJ, ASCII PLY and binary little-endian PLY
//   bvh   — writeBvh of a small hand-made 3-joint clip (two Euler orders, End Site)
//   npz   — stored / deflate members, the three ZIP64 styles (tests/npz_writer.h), float32/64, Fortran
//   safetensors — encodeSafetensors, F32 and F16, with metadata
//   request — request JSON in the documented schema
// usage: make_seeds OUTDIR   (writes OUTDIR/<target>/seed_*)
#include <filesystem>
#include <fstream>
#include <sstream>

#include <tiny_gltf.h>

#include "longmotion/bvh.h"
#include "longmotion/gltf_export.h"
#include "longmotion/nn/safetensors.h"
#include "longmotion/room_generator.h"
#include "longmotion/scene.h"
#include "npz_writer.h"

namespace fs = std::filesystem;

namespace {

fs::path outDir;

void put(const std::string& target, const std::string& name, const std::string& bytes) {
  fs::create_directories(outDir / target);
  std::ofstream f(outDir / target / name, std::ios::binary);
  f.write(bytes.data(), std::streamsize(bytes.size()));
}

lm::Scene boxScene() {
  std::vector<lm::Vec3> v;
  std::vector<Eigen::Vector3i> f;
  lm::appendBoxMesh(lm::Vec3(0, 0, 0), lm::Vec3(1, 0.45f, 0.5f), v, f);
  lm::appendBoxMesh(lm::Vec3(-2, -0.1f, -2), lm::Vec3(3, 0, 3), v, f);
  lm::Scene s;
  s.vertices.resize(Eigen::Index(v.size()), 3);
  for (size_t i = 0; i < v.size(); ++i) s.vertices.row(Eigen::Index(i)) = v[i].transpose();
  s.faces.resize(Eigen::Index(f.size()), 3);
  for (size_t i = 0; i < f.size(); ++i) s.faces.row(Eigen::Index(i)) = f[i].transpose();
  s.faceObject.assign(f.size(), 0);
  lm::SceneObject o;
  o.name = "chair";
  o.triangleCount = int(f.size());
  s.objects.push_back(o);
  return s;
}

std::string glbOf(const lm::Scene& s) {
  lm::GlbContent c;
  for (const auto& o : s.objects) {
    lm::GlbStaticMesh m;
    m.name = o.name;
    m.positions = s.vertices;
    m.faces = s.faces.middleRows(o.firstTriangle, o.triangleCount);
    c.meshes.push_back(m);
  }
  return lm::encodeGlb(c);
}

std::string objOf(const lm::Scene& s, bool negative) {
  std::ostringstream o;
  o << "# longmotion seed\n";
  for (Eigen::Index v = 0; v < s.vertices.rows(); ++v)
    o << "v " << s.vertices(v, 0) << " " << s.vertices(v, 1) << " " << s.vertices(v, 2) << "\n";
  o << "vn 0 1 0\nvt 0 0\n";
  for (const auto& ob : s.objects) {
    o << "o " << ob.name << "\n";
    for (int f = ob.firstTriangle; f < ob.firstTriangle + ob.triangleCount; ++f) {
      o << "f";
      for (int c = 0; c < 3; ++c) {
        const long i = s.faces(f, c);
        if (negative) o << " " << (i - long(s.vertices.rows()));
        else o << " " << i + 1 << "/1/1";
      }
      o << "\n";
    }
  }
  return o.str();
}

std::string plyOf(const lm::Scene& s, bool binary) {
  std::ostringstream o;
  o << "ply\nformat " << (binary ? "binary_little_endian" : "ascii") << " 1.0\ncomment longmotion seed\n"
    << "element vertex " << s.vertices.rows() << "\nproperty float x\nproperty float y\nproperty float z\n"
    << "element face " << s.faces.rows() << "\nproperty list uchar int vertex_indices\nend_header\n";
  for (Eigen::Index v = 0; v < s.vertices.rows(); ++v) {
    if (binary) for (int c = 0; c < 3; ++c) { float x = s.vertices(v, c); o.write(reinterpret_cast<const char*>(&x), 4); }
    else o << s.vertices(v, 0) << " " << s.vertices(v, 1) << " " << s.vertices(v, 2) << "\n";
  }
  for (Eigen::Index f = 0; f < s.faces.rows(); ++f) {
    if (binary) {
      o.put(3);
      for (int c = 0; c < 3; ++c) { int32_t i = s.faces(f, c); o.write(reinterpret_cast<const char*>(&i), 4); }
    } else {
      o << "3 " << s.faces(f, 0) << " " << s.faces(f, 1) << " " << s.faces(f, 2) << "\n";
    }
  }
  return o.str();
}

std::string gltfOf(const std::string& glb) {
  tinygltf::TinyGLTF io;
  tinygltf::Model m;
  std::string err, warn;
  if (!io.LoadBinaryFromMemory(&m, &err, &warn, reinterpret_cast<const unsigned char*>(glb.data()), unsigned(glb.size())))
    throw lm::Error("make_seeds: " + err);
  std::ostringstream o;
  io.WriteGltfSceneToStream(&m, o, true, false);
  return o.str();
}

lm::BvhClip smallClip(bool zxy) {
  lm::BvhClip c;
  using C = lm::BvhChannel;
  lm::BvhJoint root;
  root.name = "Hips";
  root.channels = zxy ? std::vector<C>{C::Xposition, C::Yposition, C::Zposition, C::Zrotation, C::Xrotation, C::Yrotation}
                      : std::vector<C>{C::Xposition, C::Yposition, C::Zposition, C::Xrotation, C::Yrotation, C::Zrotation};
  lm::BvhJoint a;
  a.name = "Spine";
  a.parent = 0;
  a.offset = lm::Vec3d(0, 10, 0);
  a.channels = {C::Zrotation, C::Yrotation, C::Xrotation};
  a.firstChannel = 6;
  lm::BvhJoint b;
  b.name = "Left Leg";
  b.parent = 0;
  b.offset = lm::Vec3d(5, -3, 0);
  b.channels = {C::Xrotation};
  b.firstChannel = 9;
  b.hasEndSite = true;
  b.endSite = lm::Vec3d(0, -20, 1);
  c.joints = {root, a, b};
  c.numChannels = 10;
  c.frameTime = 1.0 / 30;
  c.frames.resize(4, 10);
  for (int f = 0; f < 4; ++f)
    for (int k = 0; k < 10; ++k) c.frames(f, k) = 0.5 * f + k * (k % 2 ? -1.5 : 2.25);
  return c;
}

std::string str(const npzw::Bytes& b) { return std::string(b.begin(), b.end()); }

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) { std::fprintf(stderr, "usage: make_seeds OUTDIR\n"); return 2; }
  outDir = argv[1];
  try {
    const lm::Scene box = boxScene();
    lm::RoomOptions ro;
    ro.seed = 3;
    ro.minSize = 3;
    ro.maxSize = 4;
    const lm::Scene room = lm::generateRoom(ro).scene;
    const std::string boxGlb = glbOf(box);
    put("glb", "seed_box.glb", boxGlb);
    put("glb", "seed_room.glb", glbOf(room));
    put("gltf", "seed_box.gltf", gltfOf(boxGlb));
    put("obj", "seed_box.obj", objOf(box, false));
    put("obj", "seed_box_negative.obj", objOf(box, true));
    put("obj", "seed_room.obj", objOf(room, false));
    put("ply", "seed_box_ascii.ply", plyOf(box, false));
    put("ply", "seed_box_binary.ply", plyOf(box, true));
    put("ply", "seed_room_binary.ply", plyOf(room, true));
    put("bvh", "seed_xyz.bvh", lm::writeBvh(smallClip(false)));
    put("bvh", "seed_zxy.bvh", lm::writeBvh(smallClip(true)));

    const std::vector<float> f32 = {1, 2, 3, 4, 5, 6};
    const std::vector<double> f64 = {0.5, -1, 2e10, 3};
    const std::vector<int32_t> i32 = {7, 8, 9};
    const npzw::Bytes a = npzw::npyOf("<f4", {2, 3}, f32), b = npzw::npyOf("<f8", {2, 2}, f64, true),
                      c = npzw::npyOf("<i4", {3}, i32, false, 2);
    put("npz", "seed_stored.npz", str(npzw::zip({{"v_template.npy", a}, {"f.npy", c}})));
    put("npz", "seed_deflate.npz", str(npzw::zip({{"a.npy", a, 8}, {"b.npy", b, 8}}, npzw::Zip64::kNone, "comment")));
    put("npz", "seed_zip64_numpy.npz", str(npzw::zip({{"a.npy", a, 8}, {"c.npy", c}}, npzw::Zip64::kNumpy)));
    put("npz", "seed_zip64_full.npz", str(npzw::zip({{"b.npy", b}, {"c.npy", c, 8}}, npzw::Zip64::kFull)));

    using lm::nn::Tensor;
    const Tensor t1 = Tensor::from({2, 3}, {1, -2, 3.5f, 0, 1e-3f, 7}), t2 = Tensor::from({4}, {0.25f, 0.5f, 1, 2}),
                 t3 = Tensor::from({1, 2, 2}, {1, 2, 3, 4});
    put("safetensors", "seed_f32.safetensors",
        lm::nn::encodeSafetensors({{"w", &t1}, {"b", &t2}}, lm::nn::Dtype::F32, {{"format", "pt"}}));
    put("safetensors", "seed_f16.safetensors", lm::nn::encodeSafetensors({{"layer.w", &t3}, {"b", &t2}}, lm::nn::Dtype::F16));

    put("request", "seed_walk.json", R"({"room": 7, "start": [1.0, 0.8], "end": [2.5, 3.0, 90], "via": [[1.5, 2.0]], "seed": 3})");
    put("request", "seed_sit.json",
        R"({"scene": "room.glb", "up": "z", "scale": 0.01, "start": [0.5, 0.5, 0], "end": [2, 2], "action": "sit",)"
        R"( "beta": [0.5, -1, 0, 0, 0, 0, 0, 0, 0, 2], "candidates": 8, "optimize": false, "interp": true})");
    put("request", "seed_min.json", R"({"start":[0,0],"end":[1,1]})");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "make_seeds: %s\n", e.what());
    return 1;
  }
  return 0;
}
