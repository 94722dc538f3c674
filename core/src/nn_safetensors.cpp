// longmotion nn — safetensors read/write (F32, F16) with validating decoder.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <sys/stat.h>

#include "longmotion/nn/safetensors.h"
#include "longmotion/atomic_write.h"

namespace lm::nn {

uint16_t floatToHalf(float value) {  // round to nearest even (F. Giesen's float_to_half_fast3_rtne)
  uint32_t f;
  std::memcpy(&f, &value, 4);
  const uint32_t f32infty = 255u << 23, f16max = (127u + 16u) << 23;
  const uint32_t denormMagicBits = ((127u - 15u) + (23u - 10u) + 1u) << 23;
  uint32_t sign = f & 0x80000000u;
  f ^= sign;
  uint16_t o;
  if (f >= f16max) {
    o = f > f32infty ? 0x7e00 : 0x7c00;  // NaN → quiet NaN, overflow → inf
  } else if (f < (113u << 23)) {         // result is subnormal or zero
    float ff, magic;
    std::memcpy(&ff, &f, 4);
    std::memcpy(&magic, &denormMagicBits, 4);
    ff += magic;
    uint32_t r;
    std::memcpy(&r, &ff, 4);
    o = uint16_t(r - denormMagicBits);
  } else {
    uint32_t mantOdd = (f >> 13) & 1u;
    f += (uint32_t(15 - 127) << 23) + 0xfffu;
    f += mantOdd;
    o = uint16_t(f >> 13);
  }
  return uint16_t(o | (sign >> 16));
}

float halfToFloat(uint16_t h) {
  uint32_t sign = uint32_t(h & 0x8000u) << 16, e = (h >> 10) & 0x1fu, m = h & 0x3ffu, bits;
  if (e == 0) {
    float v = float(m) * (1.f / 16777216.f);  // m · 2^-24
    return sign ? -v : v;
  }
  if (e == 31) bits = sign | 0x7f800000u | (m << 13);
  else bits = sign | ((e + 112u) << 23) | (m << 13);
  float out;
  std::memcpy(&out, &bits, 4);
  return out;
}

namespace {

void putU64(std::string& s, uint64_t v) {
  for (int i = 0; i < 8; ++i) s.push_back(char((v >> (8 * i)) & 0xff));
}

std::string readFile(const std::string& path) {
  struct stat st;
  if (::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) throw Error("safetensors '" + path + "': not a regular file");
  std::ifstream f(path, std::ios::binary);
  if (!f) throw Error("safetensors '" + path + "': cannot open file");
  f.seekg(0, std::ios::end);
  const std::streamoff size = f.tellg();
  if (size < 0) throw Error("safetensors '" + path + "': cannot read file (not a regular file?)");
  if (size > std::streamoff(kMaxSafetensorsBytes))
    throw Error("safetensors '" + path + "': larger than " + std::to_string(kMaxSafetensorsBytes >> 20) + " MiB");
  f.seekg(0);
  std::string bytes(size_t(size), '\0');
  if (size > 0 && !f.read(bytes.data(), size)) throw Error("safetensors '" + path + "': cannot read file");
  return bytes;
}

// Temporary file + rename (atomic_write.h): a failed save never leaves a half-written file.
void writeFile(const std::string& path, const std::string& bytes) { writeFileAtomically(path, bytes); }

}  // namespace

namespace {
constexpr const char* kQ8Suffix = ".q8_scale";
bool quantizable(const Tensor& t) { return t.shape.rank >= 2 && t.numel() >= 1024; }
}  // namespace

std::string encodeSafetensors(const std::vector<NamedTensor>& tensors, Dtype dtype,
                              const std::map<std::string, std::string>& metadata) {
  // one stored entry per tensor (and a scale entry per Q8 matrix): name, dtype, source
  struct Entry {
    std::string name;
    char kind;  // 'f' F32, 'h' F16, 'q' I8 rows, 's' F32 row scales of the previous 'q'
    const Tensor* t;
  };
  std::vector<Entry> entries;
  std::set<std::string> names;
  for (const NamedTensor& nt : tensors) {
    if (!nt.tensor) throw Error("safetensors: tensor '" + nt.name + "' is null");
    if (nt.name.empty() || nt.name == "__metadata__")
      throw Error("safetensors: invalid tensor name '" + nt.name + "'");
    if (!names.insert(nt.name).second) throw Error("safetensors: duplicate tensor name '" + nt.name + "'");
    const std::string suf = kQ8Suffix;
    if (nt.name.size() >= suf.size() && nt.name.compare(nt.name.size() - suf.size(), suf.size(), suf) == 0)
      throw Error("safetensors: tensor name '" + nt.name + "' ends in the reserved '" + suf + "'");
    if (dtype == Dtype::Q8 && quantizable(*nt.tensor)) {
      entries.push_back({nt.name, 'q', nt.tensor});
      entries.push_back({nt.name + kQ8Suffix, 's', nt.tensor});
    } else {
      entries.push_back({nt.name, dtype == Dtype::F32 ? 'f' : 'h', nt.tensor});
    }
  }
  // per-row scales and int8 values of the Q8 matrices
  std::map<std::string, std::vector<float>> scales;
  std::map<std::string, std::vector<int8_t>> quant;
  for (const Entry& e : entries) {
    if (e.kind != 'q') continue;
    const int64_t rows = e.t->shape.d[0], cols = e.t->numel() / std::max<int64_t>(1, rows);
    std::vector<float>& sc = scales[e.name];
    std::vector<int8_t>& q = quant[e.name];
    sc.resize(size_t(rows));
    q.resize(size_t(e.t->numel()));
    for (int64_t r = 0; r < rows; ++r) {
      const float* x = e.t->ptr() + r * cols;
      float m = 0;
      for (int64_t c = 0; c < cols; ++c) m = std::max(m, std::abs(x[c]));
      const float step = m > 0 ? m / 127.f : 1.f;
      sc[size_t(r)] = step;
      for (int64_t c = 0; c < cols; ++c) q[size_t(r * cols + c)] = int8_t(std::lround(std::clamp(x[c] / step, -127.f, 127.f)));
    }
  }
  nlohmann::json header = nlohmann::json::object();
  uint64_t off = 0;
  auto bytesOf = [](const Entry& e) -> uint64_t {
    switch (e.kind) {
      case 'f': return uint64_t(e.t->numel()) * 4;
      case 'h': return uint64_t(e.t->numel()) * 2;
      case 'q': return uint64_t(e.t->numel());
      default: return uint64_t(e.t->shape.d[0]) * 4;
    }
  };
  for (const Entry& e : entries) {
    const uint64_t n = bytesOf(e);
    std::vector<int64_t> shape(e.t->shape.d.begin(), e.t->shape.d.begin() + e.t->shape.rank);
    if (e.kind == 's') shape = {e.t->shape.d[0]};
    const char* dt = e.kind == 'f' || e.kind == 's' ? "F32" : e.kind == 'h' ? "F16" : "I8";
    header[e.name] = {{"dtype", dt}, {"shape", shape}, {"data_offsets", {off, off + n}}};
    off += n;
  }
  if (!metadata.empty()) {
    nlohmann::json m = nlohmann::json::object();
    for (auto& kv : metadata) m[kv.first] = kv.second;
    header["__metadata__"] = m;
  }
  std::string hs = header.dump();
  while (hs.size() % 8) hs.push_back(' ');
  std::string out;
  out.reserve(8 + hs.size() + off);
  putU64(out, hs.size());
  out += hs;
  auto putF32 = [&out](float f) {
    uint32_t b;
    std::memcpy(&b, &f, 4);
    for (int k = 0; k < 4; ++k) out.push_back(char((b >> (8 * k)) & 0xff));
  };
  for (const Entry& e : entries) {
    const float* p = e.t->ptr();
    if (e.kind == 'f') {
      for (int64_t i = 0, n = e.t->numel(); i < n; ++i) putF32(p[i]);
    } else if (e.kind == 'h') {
      for (int64_t i = 0, n = e.t->numel(); i < n; ++i) {
        uint16_t h = floatToHalf(p[i]);
        out.push_back(char(h & 0xff));
        out.push_back(char(h >> 8));
      }
    } else if (e.kind == 'q') {
      for (int8_t v : quant[e.name]) out.push_back(char(v));
    } else {
      for (float v : scales[e.name.substr(0, e.name.size() - std::strlen(kQ8Suffix))]) putF32(v);
    }
  }
  return out;
}

std::map<std::string, Tensor> decodeSafetensors(const std::string& bytes, const std::string& source,
                                                std::map<std::string, std::string>* metadata) {
  const std::string pre = "safetensors '" + source + "': ";
  if (bytes.size() < 8)
    throw Error(pre + "file is " + std::to_string(bytes.size()) + " bytes, too short for the 8-byte header length");
  uint64_t hlen = 0;
  for (int i = 0; i < 8; ++i) hlen |= uint64_t(uint8_t(bytes[size_t(i)])) << (8 * i);
  if (hlen > bytes.size() - 8)
    throw Error(pre + "header length " + std::to_string(hlen) + " exceeds the " + std::to_string(bytes.size() - 8) +
                " bytes after it (truncated or not a safetensors file)");
  if (hlen > 100u * 1024u * 1024u) throw Error(pre + "header length " + std::to_string(hlen) + " exceeds 100 MB");
  nlohmann::json h = nlohmann::json::parse(bytes.begin() + 8, bytes.begin() + 8 + std::ptrdiff_t(hlen), nullptr, false);
  if (h.is_discarded()) throw Error(pre + "header is not valid JSON");
  if (!h.is_object()) throw Error(pre + "header is not a JSON object");
  const uint64_t dataSize = bytes.size() - 8 - hlen;
  const char* data = bytes.data() + 8 + hlen;
  struct Range { uint64_t b, e; std::string name; };
  std::vector<Range> ranges;
  std::map<std::string, Tensor> out;
  std::vector<std::string> int8Names;
  for (auto it = h.begin(); it != h.end(); ++it) {
    const std::string& name = it.key();
    const nlohmann::json& e = it.value();
    if (name == "__metadata__") {
      if (!e.is_object()) throw Error(pre + "__metadata__ is not an object");
      for (auto m = e.begin(); m != e.end(); ++m) {
        if (!m.value().is_string()) throw Error(pre + "__metadata__ value '" + m.key() + "' is not a string");
        if (metadata) (*metadata)[m.key()] = m.value().get<std::string>();
      }
      continue;
    }
    const std::string tp = pre + "tensor '" + name + "': ";
    if (!e.is_object()) throw Error(tp + "entry is not an object");
    if (!e.contains("dtype") || !e["dtype"].is_string()) throw Error(tp + "missing or non-string dtype");
    if (!e.contains("shape") || !e["shape"].is_array()) throw Error(tp + "missing or non-array shape");
    if (!e.contains("data_offsets") || !e["data_offsets"].is_array() || e["data_offsets"].size() != 2)
      throw Error(tp + "data_offsets must be an array [begin, end]");
    std::string dt = e["dtype"].get<std::string>();
    size_t es;
    if (dt == "F32") es = 4;
    else if (dt == "F16") es = 2;
    else if (dt == "I8") es = 1, int8Names.push_back(name);
    else throw Error(tp + "dtype '" + dt + "' is not supported (F32, F16 and I8 with row scales only)");
    std::vector<int64_t> dims;
    for (auto& d : e["shape"]) {
      if (!d.is_number_integer() || d.get<int64_t>() < 0) throw Error(tp + "shape entries must be non-negative integers");
      dims.push_back(d.get<int64_t>());
    }
    if (dims.size() > size_t(kMaxRank))
      throw Error(tp + "rank " + std::to_string(dims.size()) + " exceeds " + std::to_string(kMaxRank));
    uint64_t numel = 1;
    for (int64_t d : dims) {
      if (d > 0 && numel > dataSize / uint64_t(d)) { numel = dataSize + 1; break; }
      numel *= uint64_t(d);
    }
    for (auto& o : e["data_offsets"])
      if (!o.is_number_unsigned() && !(o.is_number_integer() && o.get<int64_t>() >= 0))
        throw Error(tp + "data_offsets must be non-negative integers");
    uint64_t b = e["data_offsets"][0].get<uint64_t>(), en = e["data_offsets"][1].get<uint64_t>();
    if (b > en || en > dataSize)
      throw Error(tp + "data_offsets [" + std::to_string(b) + ", " + std::to_string(en) + "] out of range (data section has " +
                  std::to_string(dataSize) + " bytes)");
    if (numel > dataSize || en - b != numel * es)
      throw Error(tp + "data_offsets span " + std::to_string(en - b) + " bytes but " + dt + " shape needs " +
                  (numel > dataSize ? std::string("more than the file holds") : std::to_string(numel * es)));
    ranges.push_back({b, en, name});
    Tensor t(Shape::fromVector(dims));
    float* p = t.ptr();
    const unsigned char* src = reinterpret_cast<const unsigned char*>(data + b);
    if (es == 4) {
      for (uint64_t i = 0; i < numel; ++i) {
        uint32_t v = uint32_t(src[4 * i]) | (uint32_t(src[4 * i + 1]) << 8) | (uint32_t(src[4 * i + 2]) << 16) |
                     (uint32_t(src[4 * i + 3]) << 24);
        std::memcpy(p + i, &v, 4);
      }
    } else if (es == 2) {
      for (uint64_t i = 0; i < numel; ++i) p[i] = halfToFloat(uint16_t(src[2 * i] | (src[2 * i + 1] << 8)));
    } else {
      for (uint64_t i = 0; i < numel; ++i) p[i] = float(int8_t(src[i]));
    }
    out[name] = std::move(t);
  }
  // I8 matrices: dequantize with their row scales (Dtype::Q8), which are then not tensors of their own
  for (const std::string& name : int8Names) {
    const std::string tp = pre + "tensor '" + name + "': ";
    auto it = out.find(name + kQ8Suffix);
    Tensor& q = out[name];
    if (it == out.end()) throw Error(tp + "I8 without its row scales '" + name + kQ8Suffix + "'");
    const int64_t rows = q.shape.rank >= 1 ? q.shape.d[0] : 0;
    if (q.shape.rank < 2 || it->second.shape.rank != 1 || it->second.shape.d[0] != rows)
      throw Error(tp + "I8 needs rank >= 2 and " + std::to_string(rows) + " row scales, got " + it->second.shape.str());
    const int64_t cols = rows > 0 ? q.numel() / rows : 0;
    for (int64_t r = 0; r < rows; ++r) {
      const float sc = it->second.ptr()[r];
      if (!std::isfinite(sc)) throw Error(tp + "row scale " + std::to_string(r) + " is not finite");
      float* row = q.ptr() + r * cols;
      for (int64_t c = 0; c < cols; ++c) row[c] *= sc;
    }
    out.erase(it);
  }
  for (auto& kv : out) {
    const std::string suf = kQ8Suffix;
    if (kv.first.size() >= suf.size() && kv.first.compare(kv.first.size() - suf.size(), suf.size(), suf) == 0)
      throw Error(pre + "tensor '" + kv.first + "': row scales without their I8 tensor");
  }
  std::sort(ranges.begin(), ranges.end(), [](const Range& a, const Range& b) { return a.b < b.b; });
  for (size_t i = 1; i < ranges.size(); ++i)
    if (ranges[i].b < ranges[i - 1].e && ranges[i].e > ranges[i].b)
      throw Error(pre + "tensors '" + ranges[i - 1].name + "' and '" + ranges[i].name + "' overlap");
  return out;
}

void saveSafetensors(const std::string& path, const std::vector<NamedTensor>& tensors, Dtype dtype,
                     const std::map<std::string, std::string>& metadata) {
  writeFile(path, encodeSafetensors(tensors, dtype, metadata));
}

std::map<std::string, Tensor> loadSafetensors(const std::string& path, std::map<std::string, std::string>* metadata) {
  return decodeSafetensors(readFile(path), path, metadata);
}

std::string encodeParams(const ParamStore& ps, Dtype dtype, const std::map<std::string, std::string>& metadata) {
  std::vector<NamedTensor> v;
  for (const Parameter* p : ps.all()) v.push_back({p->name, &p->value});
  return encodeSafetensors(v, dtype, metadata);
}

void saveParams(const ParamStore& ps, const std::string& path, Dtype dtype,
                const std::map<std::string, std::string>& metadata) {
  writeFile(path, encodeParams(ps, dtype, metadata));
}

void decodeParams(ParamStore& ps, const std::string& bytes, const std::string& source, bool allowExtra,
                  const std::string& prefix) {
  assignParams(ps, decodeSafetensors(bytes, source), source, allowExtra, prefix);
}

void assignParams(ParamStore& ps, const std::map<std::string, Tensor>& m, const std::string& source, bool allowExtra,
                  const std::string& prefix) {
  const std::string pre = "safetensors '" + source + "': ";
  for (const Parameter* p : ps.all()) {
    auto it = m.find(prefix + p->name);
    if (it == m.end()) throw Error(pre + "missing tensor '" + prefix + p->name + "'");
    if (it->second.shape != p->value.shape)
      throw Error(pre + "tensor '" + prefix + p->name + "' has shape " + it->second.shape.str() + ", parameter expects " +
                  p->value.shape.str());
  }
  if (!allowExtra)
    for (auto& kv : m)
      if (kv.first.compare(0, prefix.size(), prefix) == 0 && !ps.find(kv.first.substr(prefix.size())))
        throw Error(pre + "unexpected tensor '" + kv.first + "' (no such parameter)");
  for (const Parameter* p : ps.all())
    if (!m.at(prefix + p->name).data.allFinite()) throw Error(pre + "tensor '" + prefix + p->name + "' holds NaN or infinite values");
  for (Parameter* p : ps.all()) p->value.data = m.at(prefix + p->name).data;
}

void loadParams(ParamStore& ps, const std::string& path, bool allowExtra) {
  decodeParams(ps, readFile(path), path, allowExtra);
}

}  // namespace lm::nn
