// Bad input, every reader and entry point: each case feeds one kind of malformed input
// and checks the exact one-line lm::Error message (CLI cases: the "longmotion: error: " line and
// exit code 2, no output file left behind). The same cases are the table in docs/bad-input.md:
// the test regenerates the table and fails when the document differs, so the two cannot drift
// (LM_UPDATE_DOCS=1 rewrites the document's table instead). Fuzzer findings have regression
// cases here too (fuzz_findings_*).
#define BOOST_TEST_MODULE bad_input
#include <boost/test/unit_test.hpp>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>

#include "cli_run.h"
#include "longmotion/atomic_write.h"
#include "longmotion/batch.h"
#include "longmotion/bvh.h"
#include "longmotion/gltf_export.h"
#include "longmotion/nn/safetensors.h"
#include "longmotion/npz.h"
#include "longmotion/request_json.h"
#include "longmotion/scene.h"
#include "npz_writer.h"

namespace fs = std::filesystem;
using namespace lm;

namespace {

// ------------------------------------------------------------------ inputs

std::string b64(const std::string& in) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string o;
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const uint32_t v = (uint8_t(in[i]) << 16) | (uint8_t(in[i + 1]) << 8) | uint8_t(in[i + 2]);
    for (int k = 3; k >= 0; --k) o += t[(v >> (6 * k)) & 63];
  }
  if (i + 1 == in.size()) {
    const uint32_t v = uint8_t(in[i]) << 16;
    o += t[(v >> 18) & 63];
    o += t[(v >> 12) & 63];
    o += "==";
  } else if (i + 2 == in.size()) {
    const uint32_t v = (uint8_t(in[i]) << 16) | (uint8_t(in[i + 1]) << 8);
    o += t[(v >> 18) & 63];
    o += t[(v >> 12) & 63];
    o += t[(v >> 6) & 63];
    o += '=';
  }
  return o;
}

std::string floats(std::initializer_list<float> v) {
  std::string s;
  for (float f : v) s.append(reinterpret_cast<const char*>(&f), 4);
  return s;
}

/// A one-triangle .gltf with an embedded buffer; `accessorCount` and the positions can be bad.
std::string gltfTriangle(const std::string& positions, long long accessorCount = 3, const std::string& uri = "") {
  const std::string u = uri.empty() ? "data:application/octet-stream;base64," + b64(positions) : uri;
  return R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],)"
         R"("meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],)"
         R"("accessors":[{"bufferView":0,"componentType":5126,"count":)" +
         std::to_string(accessorCount) + R"(,"type":"VEC3"}],"bufferViews":[{"buffer":0,"byteLength":)" +
         std::to_string(positions.size()) + R"(}],"buffers":[{"byteLength":)" + std::to_string(positions.size()) +
         R"(,"uri":")" + u + R"("}]})";
}
const std::string kTri = floats({0, 0, 0, 1, 0, 0, 0, 0, 1});

std::string boxGlb() {
  GlbStaticMesh m;
  m.name = "box";
  m.positions.resize(4, 3);
  m.positions << 0, 0, 0, 1, 0, 0, 1, 0, 1, 0, 0, 1;
  m.faces.resize(2, 3);
  m.faces << 0, 2, 1, 0, 3, 2;
  GlbContent c;
  c.meshes.push_back(m);
  return encodeGlb(c);
}

std::string bvhText(const std::string& frames, const std::string& motion) {
  return "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 3 Xposition Yposition Zposition\n\tEnd Site\n\t{\n\t\tOFFSET 0 1 0\n\t}\n}\n"
         "MOTION\nFrames: " + frames + "\nFrame Time: 0.0333333\n" + motion;
}

// one frame with long numbers: the file has room for Frames x channels, but the second frame is missing
const char* const kFrame = "0.000000000 0.000000000 0.000000000\n";

std::string npzOf(const std::vector<npzw::Member>& m, npzw::Zip64 z = npzw::Zip64::kNone) {
  const npzw::Bytes b = npzw::zip(m, z);
  return std::string(b.begin(), b.end());
}
std::vector<uint8_t> u8(const std::string& s) { return std::vector<uint8_t>(s.begin(), s.end()); }
const std::vector<float> kSix = {1, 2, 3, 4, 5, 6};

std::string le64(uint64_t v) {
  std::string s;
  for (int i = 0; i < 8; ++i) s.push_back(char((v >> (8 * i)) & 0xff));
  return s;
}
std::string safetensors(const std::string& header, const std::string& data) { return le64(header.size()) + header + data; }

std::string tmpDir() {
  const std::string d = std::string(LM_BINARY_DIR) + "/bad_input";
  fs::create_directories(d);
  return d;
}
std::string writeTmp(const std::string& name, const std::string& bytes) {
  const std::string p = tmpDir() + "/" + name;
  std::ofstream(p, std::ios::binary) << bytes;
  return p;
}

// ------------------------------------------------------------------ cases

struct Case {
  std::string entry;    ///< reader or entry point
  std::string input;    ///< the kind of bad input (one line, documented)
  std::string message;  ///< the exact error (CLI: the text after "longmotion: error: ")
  std::function<void()> run;
  std::string cliArgs;  ///< CLI cases: arguments (run instead of `run`)
};

std::string sceneErr(const std::string& bytes, const std::string& name, ImportOptions o = {}) {
  loadSceneFromMemory(bytes, name, o);
  return "";
}

std::vector<Case> cases() {
  std::vector<Case> c;
  auto add = [&](const std::string& entry, const std::string& input, const std::string& msg, std::function<void()> f) {
    c.push_back({entry, input, msg, std::move(f), ""});
  };
  auto cli = [&](const std::string& entry, const std::string& input, const std::string& msg, const std::string& args) {
    c.push_back({entry, input, msg, nullptr, args});
  };
  const std::string glb = boxGlb();

  // --- GLB
  add("GLB", "empty file", "bad.glb: empty file", [] { sceneErr("", "bad.glb"); });
  add("GLB", "wrong magic", "bad.glb: not a GLB file (bad magic or too short)",
      [] { sceneErr("glTX" + std::string(30, '\0'), "bad.glb"); });
  add("GLB", "truncated (first half)",
      "bad.glb: truncated GLB (header says " + std::to_string(glb.size()) + " bytes, file has " + std::to_string(glb.size() / 2) + ")",
      [glb] { sceneErr(glb.substr(0, glb.size() / 2), "bad.glb"); });
  add("GLB", "JSON chunk length past the end of the file", "bad.glb: invalid glTF: Invalid glTF binary.",
      [glb] { std::string g = glb; const uint32_t big = 0x7fffff00u; std::memcpy(&g[12], &big, 4); sceneErr(g, "bad.glb"); });
  add("GLB", "more triangles than the limit (maxTriangles = 1)", "bad.glb: more than 1 triangles (the scene limit)", [glb] {
    ImportOptions o;
    o.maxTriangles = 1;
    sceneErr(glb, "bad.glb", o);
  });
  // --- glTF
  add("glTF", "not JSON", "bad.gltf: invalid glTF: JSON string too short.", [] { sceneErr("{", "bad.gltf"); });
  add("glTF", "accessor count 10^9 (past its buffer)", "bad.gltf: accessor 0 reads past its buffer (truncated file?)",
      [] { sceneErr(gltfTriangle(kTri, 1000000000), "bad.gltf"); });
  add("glTF", "NaN vertex", "bad.gltf: accessor 0 vertex 1 (node 0) is not finite",
      [] { sceneErr(gltfTriangle(floats({0, 0, 0, NAN, 0, 0, 0, 0, 1})), "bad.gltf"); });
  add("glTF", "infinite vertex", "bad.gltf: accessor 0 vertex 2 (node 0) is not finite",
      [] { sceneErr(gltfTriangle(floats({0, 0, 0, 1, 0, 0, 0, 0, INFINITY})), "bad.gltf"); });
  add("glTF", "external buffer is a device (/dev/zero: would never end)", "/bad.gltf: invalid glTF: File not found : /dev/zero",
      [] { sceneErr(gltfTriangle(kTri, 3, "/dev/zero"), "/bad.gltf"); });
  // --- OBJ
  add("OBJ", "face index out of range", "bad.obj: line 3: face index 7 out of range (2 vertices so far)",
      [] { sceneErr("v 0 0 0\nv 1 0 0\nf 1 2 7\n", "bad.obj"); });
  add("OBJ", "malformed vertex", "bad.obj: line 1: bad vertex", [] { sceneErr("v 1 x 0\n", "bad.obj"); });
  add("OBJ", "NaN vertex", "bad.obj: line 2: vertex is not finite", [] { sceneErr("v 0 0 0\nv nan 0 0\n", "bad.obj"); });
  add("OBJ", "vertex beyond the float range after --scale", "bad.obj: line 1: vertex is not finite", [] {
    ImportOptions o;
    o.scale = 1e4f;
    sceneErr("v 1e36 0 0\n", "bad.obj", o);
  });
  add("OBJ", "no triangles (only degenerate faces)", "bad.obj: the scene has no triangles",
      [] { sceneErr("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n", "bad.obj"); });
  add("OBJ", "more vertices than the limit (maxVertices = 2)", "bad.obj: more than 2 vertices (the scene limit)", [] {
    ImportOptions o;
    o.maxVertices = 2;
    sceneErr("v 0 0 0\nv 1 0 0\nv 0 0 1\nf 1 2 3\n", "bad.obj", o);
  });
  add("scene", "unknown extension", "bad.fbx: unknown scene format '.fbx' (use .glb, .gltf, .obj or .ply)",
      [] { sceneErr("x", "bad.fbx"); });
  add("scene", "NaN --scale", "bad.obj: scale must be a positive number", [] {
    ImportOptions o;
    o.scale = NAN;
    sceneErr("v 0 0 0\n", "bad.obj", o);
  });
  add("scene file", "a directory", "%DIR%: not a regular file", [] { loadScene(tmpDir()); });
  add("scene file", "larger than 512 MiB (sparse file)", "%DIR%/huge.obj: larger than 512 MiB (the scene file limit)", [] {
    const std::string p = tmpDir() + "/huge.obj";
    { std::ofstream(p, std::ios::binary) << "v 0 0 0\n"; }
    fs::resize_file(p, (std::uintmax_t(512) << 20) + 1);
    try { loadScene(p); } catch (...) { fs::remove(p); throw; }
  });
  // --- PLY
  add("PLY", "wrong magic", "bad.ply: not a PLY file (missing 'ply' magic)", [] { sceneErr("plx\nend_header\n", "bad.ply"); });
  add("PLY", "truncated data", "bad.ply: PLY data ends early (truncated file?)", [] {
    sceneErr("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n1 0\n",
             "bad.ply");
  });
  add("PLY", "element count beyond 2^31", "bad.ply: PLY element 'vertex' has a bad count",
      [] { sceneErr("ply\nformat ascii 1.0\nelement vertex 99999999999\nend_header\n", "bad.ply"); });
  add("PLY", "big-endian format", "bad.ply: PLY format 'binary_big_endian' is not supported (ascii or binary_little_endian)",
      [] { sceneErr("ply\nformat binary_big_endian 1.0\nend_header\n", "bad.ply"); });
  add("PLY", "NaN vertex", "bad.ply: PLY vertex 0 is not finite", [] {
    sceneErr("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\nnan 0 0\n",
             "bad.ply");
  });
  add("PLY", "negative list length in the vertex element (binary)", "bad.ply: PLY list with bad length", [] {
    std::string s = "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
                    "property list char int extra\nend_header\n" + floats({0, 0, 0});
    s.push_back(char(-1));
    sceneErr(s, "bad.ply");
  });
  add("PLY", "face index out of range", "bad.ply: PLY face 0 has vertex index 5 out of range (1 vertices)", [] {
    sceneErr("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
             "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n3 0 0 5\n",
             "bad.ply");
  });
  add("PLY", "fuzz: face index 7e124 (the message's integer cast was undefined)", "bad.ply: PLY face 0 has vertex index 7e+124 out of range (1 vertices)", [] {
    sceneErr("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
             "element face 1\nproperty list uchar double vertex_indices\nend_header\n0 0 0\n3 0 0 7e124\n",
             "bad.ply");
  });
  // --- BVH
  add("BVH", "fuzz: two CHANNELS lines in one joint (read past the frame row)", "bad.bvh: line 6: joint Hips has a second CHANNELS line",
      [] { parseBvh("HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 1 Xrotation\n\tCHANNELS 1 Yrotation\n}\n", "bad.bvh"); });
  add("BVH", "wrong magic", "bad.bvh: line 1: expected 'HIERARCHY', found 'HIERARCH'", [] { parseBvh("HIERARCH\n", "bad.bvh"); });
  add("BVH", "truncated frames", "bad.bvh: line 15: frame 1 has 0 of 3 values (file truncated?)",
      [] { parseBvh(bvhText("2", kFrame), "bad.bvh"); });
  add("BVH", "Frames 10^6 in a small file (refused before allocating 10^6 x channels)",
      "bad.bvh: line 13: Frames: 1000000 frames of 3 channels cannot fit in the 7 bytes left (file truncated?)",
      [] { parseBvh(bvhText("1000000", "0 0 0\n"), "bad.bvh"); });
  add("BVH", "Frames beyond the limit", "bad.bvh: line 12: Frames must be an integer in [1, 1000000]",
      [] { parseBvh(bvhText("1000001", "0 0 0\n"), "bad.bvh"); });
  add("BVH", "NaN value", "bad.bvh: line 14: non-finite value 'nan'", [] { parseBvh(bvhText("1", "0 nan 0\n"), "bad.bvh"); });
  add("BVH", "CHANNELS count 7", "bad.bvh: line 5: CHANNELS count must be 0..6",
      [] { parseBvh("HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 7 Xposition\n}\n", "bad.bvh"); });
  add("BVH file", "a directory", "%DIR%: not a regular file", [] { loadBvh(tmpDir()); });
  // --- NPZ
  add("NPZ", "not a zip", "bad.npz: not a zip file (no end-of-central-directory record)",
      [] { readNpzBytes(u8(std::string(64, 'x')), "bad.npz"); });
  add("NPZ", "truncated (last 30 bytes cut)", "bad.npz: not a zip file (no end-of-central-directory record)", [] {
    const std::string z = npzOf({{"a.npy", npzw::npyOf("<f4", {2, 3}, kSix)}});
    readNpzBytes(u8(z.substr(0, z.size() - 30)), "bad.npz");
  });
  add("NPZ", "CRC mismatch", "bad.npz: a.npy: CRC-32 mismatch (stored 0x00000000, computed 0xa2de9c7c)", [] {
    std::string z = npzOf({{"a.npy", npzw::npyOf("<f4", {2, 3}, kSix)}});
    for (size_t p = 0; p + 4 <= z.size(); ++p)  // zero the CRC in the central directory entry
      if (z.compare(p, 4, "PK\x01\x02") == 0) std::memset(&z[p + 16], 0, 4);
    readNpzBytes(u8(z), "bad.npz");
  });
  add("NPZ", "shape larger than the data", "bad.npz: a.npy: truncated .npy data (24 bytes, shape needs 4000000000000)",
      [] { readNpzBytes(u8(npzOf({{"a.npy", npzw::npy("<f4", {1000000, 1000000}, kSix.data(), 24)}})), "bad.npz"); });
  add("NPZ", "unsupported dtype", "bad.npz: a.npy: unsupported dtype '<c16'",
      [] { readNpzBytes(u8(npzOf({{"a.npy", npzw::npy("<c16", {1}, kSix.data(), 16)}})), "bad.npz"); });
  add("NPZ", "deflate member claiming 10^9 bytes from 88 (zip bomb)", "bad.npz: a.npy: corrupt deflate stream (88 bytes cannot expand to 1000000000)", [] {
    std::string z = npzOf({{"a.npy", npzw::npyOf("<f4", {2, 3}, kSix), 8}});
    for (size_t p = 0; p + 4 <= z.size(); ++p)  // the central directory's uncompressed size
      if (z.compare(p, 4, "PK\x01\x02") == 0) { const uint32_t v = 1000000000u; std::memcpy(&z[p + 24], &v, 4); }
    readNpzBytes(u8(z), "bad.npz");
  });
  add("NPZ file", "a directory", "%DIR%: not a regular file", [] { readNpz(tmpDir()); });
  // --- safetensors
  add("safetensors", "shorter than 8 bytes", "safetensors 'bad.safetensors': file is 3 bytes, too short for the 8-byte header length",
      [] { nn::decodeSafetensors("abc", "bad.safetensors"); });
  add("safetensors", "header length 2^60",
      "safetensors 'bad.safetensors': header length 1152921504606846976 exceeds the 2 bytes after it (truncated or not a safetensors file)",
      [] { nn::decodeSafetensors(le64(uint64_t(1) << 60) + "{}", "bad.safetensors"); });
  add("safetensors", "header not JSON", "safetensors 'bad.safetensors': header is not valid JSON",
      [] { nn::decodeSafetensors(safetensors("{x", ""), "bad.safetensors"); });
  add("safetensors", "unsupported dtype", "safetensors 'bad.safetensors': tensor 'w': dtype 'I64' is not supported (F32, F16 and I8 with row scales only)",
      [] { nn::decodeSafetensors(safetensors(R"({"w":{"dtype":"I64","shape":[1],"data_offsets":[0,8]}})", std::string(8, '\0')), "bad.safetensors"); });
  add("safetensors", "huge shape", "safetensors 'bad.safetensors': tensor 'w': data_offsets span 4 bytes but F32 shape needs more than the file holds",
      [] { nn::decodeSafetensors(safetensors(R"({"w":{"dtype":"F32","shape":[4294967296,4294967296],"data_offsets":[0,4]}})", std::string(4, '\0')), "bad.safetensors"); });
  add("safetensors", "data_offsets past the data", "safetensors 'bad.safetensors': tensor 'w': data_offsets [0, 400] out of range (data section has 4 bytes)",
      [] { nn::decodeSafetensors(safetensors(R"({"w":{"dtype":"F32","shape":[100],"data_offsets":[0,400]}})", std::string(4, '\0')), "bad.safetensors"); });
  add("safetensors", "overlapping tensors", "safetensors 'bad.safetensors': tensors 'a' and 'b' overlap", [] {
    nn::decodeSafetensors(safetensors(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},"b":{"dtype":"F32","shape":[2],"data_offsets":[4,12]}})",
                                      std::string(12, '\0')),
                          "bad.safetensors");
  });
  add("safetensors file", "a directory", "safetensors '%DIR%': not a regular file", [] { nn::loadSafetensors(tmpDir()); });
  add("safetensors weights", "NaN in a parameter", "safetensors 'bad.safetensors': tensor 'w' holds NaN or infinite values", [] {
    nn::ParamStore ps;
    ps.add("w", {2});
    const nn::Tensor t = nn::Tensor::from({2}, {1, NAN});
    nn::decodeParams(ps, nn::encodeSafetensors({{"w", &t}}), "bad.safetensors");
  });
  // --- request JSON
  add("request JSON", "not JSON", "bad.json: invalid JSON: parse error at line 1, column 2: syntax error while parsing object key - unexpected end of input; expected string literal",
      [] { parseRequestJson("{", "bad.json"); });
  add("request JSON", "not an object", "bad.json: a request must be a JSON object, not array", [] { parseRequestJson("[1,2]", "bad.json"); });
  add("request JSON", "unknown key",
      "bad.json: unknown key 'strat' (scene, room, up, scale, start, end, via, action, beta, seed, candidates, optimize, foot_lock, locomotion, snap, interp, steps)",
      [] { parseRequestJson(R"({"strat":[0,0]})", "bad.json"); });
  add("request JSON", "number overflowing to infinity (1e999)", "bad.json: invalid JSON: number overflow parsing '1e999'",
      [] { parseRequestJson(R"({"start":[1e999,0]})", "bad.json"); });
  add("request JSON", "NaN as a string", "bad.json: start: must be a number, not string", [] { parseRequestJson(R"({"start":["NaN",0]})", "bad.json"); });
  add("request JSON", "start with one number", "bad.json: start: must be [x, z] or [x, z, heading_deg]", [] { parseRequestJson(R"({"start":[1]})", "bad.json"); });
  add("request JSON", "seed out of range", "bad.json: seed: 1e+20 is out of range [0, 9.007e+15]", [] { parseRequestJson(R"({"seed":1e20})", "bad.json"); });
  add("request JSON", "seed not an integer", "bad.json: seed: '1.5' is not an integer", [] { parseRequestJson(R"({"seed":1.5})", "bad.json"); });
  add("request JSON", "candidates 0", "bad.json: candidates: 0 is out of range [1, 64]", [] { parseRequestJson(R"({"candidates":0})", "bad.json"); });
  add("request JSON", "11 beta values", "bad.json: beta: 11 values given, at most 10 allowed", [] { parseRequestJson(R"({"beta":[0,0,0,0,0,0,0,0,0,0,0]})", "bad.json"); });
  add("request JSON", "beta out of [-5, 5]", "bad.json: beta: 9 is out of range [-5, 5]", [] { parseRequestJson(R"({"beta":[9]})", "bad.json"); });
  add("request JSON", "65 via points", "bad.json: via: 65 points given, at most 64 allowed", [] {
    std::string v = "[0,0]";
    for (int i = 0; i < 64; ++i) v += ",[0,0]";
    parseRequestJson(R"({"via":[)" + v + "]}", "bad.json");
  });
  add("request JSON", "unknown action", "bad.json: action: unknown action 'run' (expected walk, sit or lie)", [] { parseRequestJson(R"({"action":"run"})", "bad.json"); });
  add("request JSON", "both scene and room", "bad.json: give exactly one of scene or room", [] { parseRequestJson(R"({"scene":"a.glb","room":3})", "bad.json"); });
  add("request JSON", "optimize not a boolean", "bad.json: optimize: must be true or false", [] { parseRequestJson(R"({"optimize":"no"})", "bad.json"); });
  add("request JSON", "start beyond the float range (1e300)", "bad.json: start: is out of the float range",
      [] { parseRequestJson(R"({"start":[1e300,0]})", "bad.json"); });
  add("request file", "a directory", "%DIR%: not a regular file", [] { loadRequestJson(tmpDir()); });
  add("request JSON", "larger than 1 MiB", "bad.json: larger than 1048576 bytes (not a request file?)",
      [] { parseRequestJson(std::string(kMaxRequestBytes + 1, ' '), "bad.json"); });
  // --- batch job lines (longmotion batch records these in the index and goes on)
  auto line = [](const std::string& text) { parseBatchLine(text, 3, "jobs.jsonl:3", kBatchJson); };
  add("batch job line", "malformed JSON", "jobs.jsonl:3: invalid JSON: parse error at line 1, column 11: syntax error while parsing object key - unexpected end of input; expected string literal",
      [line] { line(R"({"id":"a",)"); });
  add("batch job line", "NaN (not JSON)", "jobs.jsonl:3: invalid JSON: parse error at line 1, column 41: syntax error while parsing value - invalid literal; last read: '\"start\":[N'",
      [line] { line(R"({"id":"a","room":1,"end":[1,1],"start":[NaN,1]})"); });
  add("batch job line", "unknown key",
      "jobs.jsonl:3: unknown key 'speed' (scene, room, up, scale, start, end, via, action, beta, seed, candidates, optimize, foot_lock, locomotion, snap, interp, steps)",
      [line] { line(R"({"id":"a","room":1,"start":[1,1],"end":[2,2],"speed":2})"); });
  add("batch job line", "no id", "jobs.jsonl:3: id: missing (every line needs a unique \"id\")",
      [line] { line(R"({"room":1,"start":[1,1],"end":[2,2]})"); });
  add("batch job line", "id with a path", "jobs.jsonl:3: id: must be 1-100 characters of A-Z a-z 0-9 . _ - and not start with '.'",
      [line] { line(R"({"id":"../a","room":1,"start":[1,1],"end":[2,2]})"); });
  add("batch job line", "unknown output", "jobs.jsonl:3: outputs: unknown output 'png' (glb, json, npz, bvh)",
      [line] { line(R"({"id":"a","room":1,"start":[1,1],"end":[2,2],"outputs":["png"]})"); });
  add("batch job line", "no scene", "jobs.jsonl:3: give one of scene or room", [line] { line(R"({"id":"a","start":[1,1],"end":[2,2]})"); });
  add("batch shard", "SLURM_ARRAY_TASK_ID not a number", "SLURM_ARRAY_TASK_ID: '1x' is not a non-negative integer", [] {
    batchShardFromEnvironment([](const char* k) { return std::string(k) == "SLURM_ARRAY_TASK_ID" ? "1x" : "4"; }, 0);
  });
  add("batch shard", "Kubernetes index without --shards", "JOB_COMPLETION_INDEX is set but the shard count is not: give --shards N", [] {
    batchShardFromEnvironment([](const char* k) { return std::string(k) == "JOB_COMPLETION_INDEX" ? "2" : nullptr; }, 0);
  });
  // --- output files
  add("output file", "path is a directory", "%DIR%: is a directory", [] { writeFileAtomically(tmpDir(), "x"); });
  add("output file", "parent is a file", "%DIR%/file.txt/out.glb: cannot create directory %DIR%/file.txt: Not a directory", [] {
    writeTmp("file.txt", "x");
    writeFileAtomically(tmpDir() + "/file.txt/out.glb", "x");
  });
  // --- CLI
  cli("CLI synthesize", "--start nan,1", "--start: 'nan' is not a finite number", "synthesize --room 7 --start nan,1 --end 1,1");
  cli("CLI synthesize", "--end inf,1", "--end: 'inf' is not a finite number", "synthesize --room 7 --start 1,1 --end inf,1");
  cli("CLI synthesize", "--start 1e39,0 (beyond float)", "--start: a value is out of the float range", "synthesize --room 7 --start 1e39,0 --end 1,1");
  cli("CLI synthesize", "--via with NaN", "--via: 'nan,1' is not x,z (points are separated by ';')", "synthesize --room 7 --start 1,1 --end 2,2 --via nan,1");
  cli("CLI synthesize", "--seed -1", "--seed: -1 is out of range [0, 9.007e+15]", "synthesize --room 7 --start 1,1 --end 2,2 --seed -1");
  cli("CLI synthesize", "--candidates 0", "--candidates: 0 is out of range [1, 64]", "synthesize --room 7 --start 1,1 --end 2,2 --candidates 0");
  cli("CLI synthesize", "--beta with 11 values", "--beta: 11 values given, at most 10 allowed", "synthesize --room 7 --start 1,1 --end 2,2 --beta 0,0,0,0,0,0,0,0,0,0,0");
  cli("CLI synthesize", "--stages with an infinite weight", "--stages: '20,0.01,inf,1,1,1' is not iterations,lr,contact,collision,smooth,foot with sane values",
      "synthesize --room 7 --start 1,1 --end 2,2 --stages 20,0.01,inf,1,1,1");
  cli("CLI synthesize", "--scale nan", "--scale: 'nan' is not a finite number", "synthesize --scene x.obj --scale nan --start 1,1 --end 2,2");
  cli("CLI synthesize", "missing scene file", "missing.glb: cannot open file", "synthesize --scene missing.glb --start 1,1 --end 2,2");
  cli("CLI synthesize", "--request with an unknown key",
      "%DIR%/typo.json: unknown key 'ned' (scene, room, up, scale, start, end, via, action, beta, seed, candidates, optimize, foot_lock, locomotion, snap, interp, steps)",
      "synthesize --request %DIR%/typo.json");
  cli("CLI synthesize", "--steps with an unknown kind", "--steps: step 2 'jump@1,2': unknown kind 'jump' (walk, sit or lie)",
      "synthesize --room 7 --start 3,3.5 --steps \"walk@2,2; jump@1,2\"");
  cli("CLI synthesize", "--steps with seconds out of range", "--steps: step 1 'sit@1.35,5.75:90': seconds must be a number within [0, 60]",
      "synthesize --room 7 --start 3,3.5 --steps sit@1.35,5.75:90");
  cli("CLI synthesize", "--steps with a lying step", "request: step 1 (lie): lying is not supported by the committed motion database (no lie-down transitions yet); use walk or sit steps",
      "synthesize --room 7 --start 3,3.5 --steps lie@1.35,5.75:3");
  cli("CLI synthesize", "--request without start", "synthesize: --start x,z and --end x,z (or --steps) are required", "synthesize --request %DIR%/nostart.json");
  cli("CLI synthesize", "start inside furniture",
      "request: start (1.30, 1.00) is not walkable (inside or within the body radius of an obstacle, or off the floor); the nearest walkable point (0.88, 1.02) is 0.43 m away",
      "synthesize --room 7 --start 1.3,1 --end 2.9,1.0 --out %DIR%/unwalkable.glb");
  cli("CLI synthesize", "start in furniture, strict points (--snap 0)",
      "request: start (1.00, 1.00) is not walkable (inside or within the body radius of an obstacle, or off the floor); the nearest walkable point (0.88, 1.02) is 0.13 m away",
      "synthesize --room 7 --start 1,1 --end 2.9,1.0 --snap 0 --out %DIR%/unwalkable.glb");
  cli("CLI synthesize", "--snap out of range", "--snap: 3 is out of range [0, 2]",
      "synthesize --room 7 --start 1,1 --end 2.9,1.0 --snap 3 --out %DIR%/unwalkable.glb");
  cli("CLI synthesize", "unreachable goal (outside the room)",
      "request: end (50.00, 50.00) is not walkable (inside or within the body radius of an obstacle, or off the floor); the nearest walkable point (3.28, 6.08) is 64.13 m away",
      "synthesize --room 7 --start 0.5,4.63 --end 50,50 --out %DIR%/unreachable.glb");
  cli("CLI synthesize", "--action lie",
      "request: action lie is not supported by these weights: the training data has no lying motion (see models/README.md); use walk or sit",
      "synthesize --room 7 --start 0.5,4.63 --end 1.3,4.0 --action lie --out %DIR%/lie.glb");
  cli("CLI batch", "--shard 4/4", "--shard: '4/4': the index must be below the count (shards are 0..N-1)",
      "batch %DIR%/typo.json --out %DIR%/batch --shard 4/4");
  cli("CLI batch", "--shard without a count", "--shard: '3' is not I/N (e.g. 0/4)", "batch %DIR%/typo.json --out %DIR%/batch --shard 3");
  cli("CLI batch", "no --out", "batch: --out DIR is required", "batch %DIR%/typo.json");
  cli("CLI batch", "missing job list", "%DIR%/missing.jsonl: cannot open file", "batch %DIR%/missing.jsonl --out %DIR%/batch");
  cli("CLI batch", "--shards without an array index in the environment",
      "--shards 4 needs an array index in the environment (SLURM_ARRAY_TASK_ID, JOB_COMPLETION_INDEX or AWS_BATCH_JOB_ARRAY_INDEX); give --shard I/N otherwise",
      "batch %DIR%/typo.json --out %DIR%/batch --shards 4");
  cli("CLI batch", "batch-merge of a folder without an index", "%DIR%: no index folder (run longmotion batch --out %DIR% first)", "batch-merge %DIR%");
  cli("CLI batch", "batch-plan without scenes", "batch-plan: no scenes (give --scenes DIR and/or --rooms N)", "batch-plan --out %DIR%/plan.jsonl");
  cli("CLI inspect", "inspect bvh of a truncated file", "%DIR%/trunc.bvh: line 15: frame 1 has 0 of 3 values (file truncated?)", "inspect bvh %DIR%/trunc.bvh");
  cli("CLI inspect", "inspect scene of a directory", "%DIR%: not a regular file", "inspect scene %DIR%");
  cli("CLI inspect", "inspect body --smplx of a non-zip", "%DIR%/typo.json: not a zip file (no end-of-central-directory record)",
      "inspect body --smplx %DIR%/typo.json");
  return c;
}

std::string subst(std::string s) {
  const std::string d = tmpDir();
  for (size_t p; (p = s.find("%DIR%")) != std::string::npos;) s.replace(p, 5, d);
  return s;
}

std::string messageOf(const Case& k) {
  if (!k.cliArgs.empty()) {
    ::setenv("LONGMOTION_MODELS", (std::string(LM_SOURCE_DIR) + "/models").c_str(), 0);
    writeTmp("typo.json", R"({"room": 7, "start": [1, 1], "ned": [2, 2]})");
    writeTmp("nostart.json", R"({"room": 7, "end": [2, 2]})");
    writeTmp("trunc.bvh", bvhText("2", kFrame));
    const clirun::Result r = clirun::run(subst(k.cliArgs), "bad_input");
    BOOST_CHECK_MESSAGE(r.code == 2, k.cliArgs << ": exit code " << r.code);
    std::string line = r.err;
    while (!line.empty() && line.back() == '\n') line.pop_back();
    BOOST_CHECK_MESSAGE(line.find('\n') == std::string::npos, k.cliArgs << ": more than one stderr line: " << r.err);
    const std::string pre = "longmotion: error: ";
    BOOST_CHECK_MESSAGE(line.rfind(pre, 0) == 0, k.cliArgs << ": " << line);
    return line.rfind(pre, 0) == 0 ? line.substr(pre.size()) : line;
  }
  try {
    k.run();
  } catch (const Error& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("NOT lm::Error: ") + e.what();
  }
  return "(no error)";
}

// Markdown table row (the message in backticks; '|' never occurs in the messages).
std::string row(const Case& k) {
  const std::string input = k.cliArgs.empty() ? k.input : k.input + " (`longmotion " + k.cliArgs + "`)";
  return "| " + k.entry + " | " + input + " | `" + k.message + "` | test_bad_input |";
}

}  // namespace

BOOST_AUTO_TEST_CASE(every_bad_input_gets_its_exact_message) {
  fs::remove_all(tmpDir());  // a clean scratch directory: failed_cli_runs_leave_no_output_file looks at it
  for (const Case& k : cases()) {
    const std::string got = messageOf(k);
    BOOST_CHECK_MESSAGE(got == subst(k.message), k.entry << " / " << k.input << ":\n  expected: " << subst(k.message) << "\n  got:      " << got);
  }
}

BOOST_AUTO_TEST_CASE(failed_cli_runs_leave_no_output_file) {
  // the unreachable-goal and lie cases above name --out files: neither they nor temporaries exist
  for (const auto& e : fs::directory_iterator(tmpDir())) {
    const std::string n = e.path().filename().string();
    BOOST_CHECK_MESSAGE(n.find(".glb") == std::string::npos, "left behind: " << n);
    BOOST_CHECK_MESSAGE(n.find(".tmp") == std::string::npos, "left behind: " << n);
  }
}

// fuzz_glb / fuzz_gltf / fuzz_obj (first minute): a "chair" 10^24 m wide made detectAffordances
// convert 8e25 cells to int (UBSan: float-cast-overflow) or allocate a 6 GB top-surface grid
// (libFuzzer: out-of-memory). Objects wider than 50 m now get no seat; the scene still loads.
BOOST_AUTO_TEST_CASE(fuzz_findings_huge_seat_loads_without_affordance) {
  for (const char* big : {"1e24", "2.5e24", "1e30"}) {
    const std::string obj = std::string("o chair\nv 0 0.5 0\nv ") + big + " 0.5 0\nv 0 0.5 " + big +
                            "\nv 0 0 0\nv 0.4 0 0\nv 0 0 0.4\nf 1 3 2\no floor\nf 4 6 5\n";
    const Scene s = loadSceneFromMemory(obj, "huge.obj");
    BOOST_REQUIRE_EQUAL(s.objects.size(), 2u);
    BOOST_CHECK_EQUAL(s.objects[0].category, "chair");
    BOOST_CHECK(s.objects[0].affordances.empty());
  }
  // the same as a .gltf (the fuzz_gltf input had a node scale of 2.5e24)
  const std::string g = gltfTriangle(floats({0, 0.5f, 0, 1, 0.5f, 0, 0, 0.5f, 1}));
  std::string named = g;
  named.replace(named.find(R"("nodes":[{"mesh":0}])"), 20, R"("nodes":[{"mesh":0,"name":"chair","scale":[2.5e24,1,2.5e24]}])");
  const Scene s = loadSceneFromMemory(named, "huge.gltf");
  BOOST_CHECK(s.objects.at(0).affordances.empty());
}

BOOST_AUTO_TEST_CASE(atomic_write_keeps_devices_and_old_files) {
  // /dev/null stays a device (a rename over it would replace the node)
  writeFileAtomically("/dev/null", "discarded");
  BOOST_CHECK(fs::is_character_file("/dev/null"));
  // a failed write leaves the previous file intact
  const std::string p = writeTmp("keep.txt", "old");
  BOOST_CHECK_THROW(writeFileAtomically(p + "/sub/x", "new"), Error);
  BOOST_CHECK_EQUAL(clirun::slurp(p), "old");
  writeFileAtomically(p, "new");
  BOOST_CHECK_EQUAL(clirun::slurp(p), "new");
}

BOOST_AUTO_TEST_CASE(request_json_fills_the_request) {
  const RequestFile rf = parseRequestJson(
      R"({"room": 7, "start": [0.5, 4.63, 90], "end": [2, 3], "via": [[1, 2]], "action": "sit", "beta": [1, -1],)"
      R"( "seed": 12, "candidates": 3, "optimize": false, "interp": true})",
      "r.json");
  BOOST_REQUIRE(rf.room && !rf.scene);
  BOOST_CHECK_EQUAL(*rf.room, 7u);
  BOOST_CHECK(rf.hasStart && rf.hasEnd);
  BOOST_CHECK_CLOSE(rf.request.start.y(), 4.63f, 1e-4);
  BOOST_REQUIRE(rf.request.startHeadingDeg);
  BOOST_CHECK_EQUAL(*rf.request.startHeadingDeg, 90.0f);
  BOOST_CHECK(!rf.request.endHeadingDeg);
  BOOST_REQUIRE_EQUAL(rf.request.via.size(), 1u);
  BOOST_CHECK(rf.request.action == EndAction::Sit);
  BOOST_CHECK_EQUAL(rf.request.beta[1], -1.0f);
  BOOST_CHECK_EQUAL(rf.request.beta[2], 0.0f);
  BOOST_CHECK_EQUAL(rf.request.seed, 12u);
  BOOST_CHECK_EQUAL(rf.request.candidates, 3);
  BOOST_CHECK(!rf.request.optimize);
  BOOST_CHECK(!rf.request.useNetworks);
  const RequestFile s = parseRequestJson(R"({"scene": "a.obj", "up": "z", "scale": 0.01})", "s.json");
  BOOST_CHECK(s.scene && *s.scene == "a.obj" && s.up == 'z' && !s.hasStart);
}

BOOST_AUTO_TEST_CASE(request_file_and_flags_give_the_cli_result) {
  ::setenv("LONGMOTION_MODELS", (std::string(LM_SOURCE_DIR) + "/models").c_str(), 0);
  // the same cheap request from a file, from flags, and from a file with flags overriding it
  const std::string d = tmpDir();
  writeTmp("req.json", R"({"room": 7, "start": [0.5, 4.63], "end": [9, 9], "seed": 3, "candidates": 1, "optimize": false})");
  const auto a = clirun::run("synthesize --request " + d + "/req.json --end 1.3,4.0 --json --out " + d + "/req.gl", "bad_input_req");
  const auto b = clirun::run("synthesize --room 7 --start 0.5,4.63 --end 1.3,4.0 --seed 3 --candidates 1 --no-optimize --json --out " + d + "/req.gl",
                             "bad_input_req");
  BOOST_REQUIRE_MESSAGE(a.code == 0, a.err);
  BOOST_REQUIRE_MESSAGE(b.code == 0, b.err);
  auto strip = [](std::string s) {  // timings and file names differ
    const size_t t = s.find("\"timings_s\"");
    return s.substr(0, t);
  };
  BOOST_CHECK_EQUAL(strip(a.out), strip(b.out));
  fs::remove(d + "/req.gl");
}

BOOST_AUTO_TEST_CASE(docs_table_matches_the_cases) {
  std::string table;
  for (const Case& k : cases()) table += row(k) + "\n";
  const std::string path = std::string(LM_SOURCE_DIR) + "/docs/bad-input.md";
  const std::string begin = "<!-- test_bad_input: begin (generated from tests/test_bad_input.cpp; LM_UPDATE_DOCS=1 rewrites it) -->\n";
  const std::string end = "<!-- test_bad_input: end -->";
  std::string doc = clirun::slurp(path);
  const size_t b = doc.find(begin), e = doc.find(end);
  BOOST_REQUIRE_MESSAGE(b != std::string::npos && e != std::string::npos && e > b, path << " lacks the generated-table markers");
  const size_t bodyStart = b + begin.size();  // the table header above the marker stays hand-written
  const std::string current = doc.substr(bodyStart, e - bodyStart);
  if (std::getenv("LM_UPDATE_DOCS")) {
    doc.replace(bodyStart, e - bodyStart, table);
    std::ofstream(path, std::ios::binary) << doc;
    return;
  }
  BOOST_CHECK_MESSAGE(current == table, path << " is out of date: run LM_UPDATE_DOCS=1 build/tests/test_bad_input");
}
