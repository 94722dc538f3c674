// Test helper: writes .npy buffers and zip (.npz) archives the way numpy does, so the reader
// can be tested on files the tests make themselves. Stored members, deflate members (zlib, raw
// deflate) and three ZIP64 styles:
//   Zip64::kNone   — classic 32-bit headers,
//   Zip64::kNumpy  — numpy.savez style: local headers forced to ZIP64 (sizes 0xFFFFFFFF + extra
//                    field 0x0001), central directory with plain 32-bit sizes,
//   Zip64::kFull   — central directory entries with 0xFFFFFFFF sizes/offsets and ZIP64 extra
//                    fields, plus a ZIP64 end-of-central-directory record and locator.
#pragma once
#include <zlib.h>

#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

namespace npzw {

using Bytes = std::vector<uint8_t>;

inline void put16(Bytes& b, uint32_t v) { b.push_back(uint8_t(v)); b.push_back(uint8_t(v >> 8)); }
inline void put32(Bytes& b, uint32_t v) { put16(b, v & 0xFFFF); put16(b, v >> 16); }
inline void put64(Bytes& b, uint64_t v) { put32(b, uint32_t(v)); put32(b, uint32_t(v >> 32)); }

/// Raw deflate (negative windowBits) with zlib at the given level and strategy.
inline Bytes deflateRaw(const Bytes& in, int level = 6, int strategy = Z_DEFAULT_STRATEGY, int memLevel = 8) {
  z_stream s;
  std::memset(&s, 0, sizeof s);
  if (deflateInit2(&s, level, Z_DEFLATED, -15, memLevel, strategy) != Z_OK) throw std::runtime_error("deflateInit2");
  Bytes out(deflateBound(&s, static_cast<uLong>(in.size())) + 64);
  s.next_in = const_cast<Bytef*>(in.data());
  s.avail_in = static_cast<uInt>(in.size());
  s.next_out = out.data();
  s.avail_out = static_cast<uInt>(out.size());
  int rc = deflate(&s, Z_FINISH);
  deflateEnd(&s);
  if (rc != Z_STREAM_END) throw std::runtime_error("deflate");
  out.resize(s.total_out);
  return out;
}

/// One .npy buffer: header (version 1, 2 or 3) padded to 64 bytes, then the raw data bytes.
inline Bytes npy(const std::string& descr, const std::vector<long long>& shape, const void* data, size_t nbytes,
                 bool fortran = false, int version = 1) {
  std::string shp = "(";
  for (size_t i = 0; i < shape.size(); ++i) shp += (i ? ", " : "") + std::to_string(shape[i]);
  shp += shape.size() == 1 ? ",)" : ")";  // numpy writes "(3,)" for one dimension
  std::string h = "{'descr': '" + descr + "', 'fortran_order': " + (fortran ? "True" : "False") + ", 'shape': " + shp + ", }";
  size_t pre = version == 1 ? 10 : 12;
  size_t total = pre + h.size() + 1;
  size_t pad = (64 - total % 64) % 64;
  h += std::string(pad, ' ') + "\n";
  Bytes b = {0x93, 'N', 'U', 'M', 'P', 'Y', uint8_t(version), 0};
  if (version == 1) put16(b, static_cast<uint32_t>(h.size()));
  else put32(b, static_cast<uint32_t>(h.size()));
  b.insert(b.end(), h.begin(), h.end());
  const uint8_t* d = static_cast<const uint8_t*>(data);
  b.insert(b.end(), d, d + nbytes);
  return b;
}

template <class T>
Bytes npyOf(const std::string& descr, const std::vector<long long>& shape, const std::vector<T>& v,
            bool fortran = false, int version = 1) {
  return npy(descr, shape, v.data(), v.size() * sizeof(T), fortran, version);
}

struct Member {
  std::string name;
  Bytes data;
  int method = 0;  ///< 0 stored, 8 deflate
  int level = 6;
  int strategy = Z_DEFAULT_STRATEGY;
};

enum class Zip64 { kNone, kNumpy, kFull };

inline Bytes zip(const std::vector<Member>& members, Zip64 mode = Zip64::kNone, const std::string& comment = "") {
  Bytes z, cd;
  for (const Member& m : members) {
    Bytes payload = m.method == 8 ? deflateRaw(m.data, m.level, m.strategy) : m.data;
    uint32_t crc = static_cast<uint32_t>(crc32(0L, m.data.data(), static_cast<uInt>(m.data.size())));
    uint64_t offset = z.size();
    bool z64local = mode != Zip64::kNone, z64cd = mode == Zip64::kFull;
    // local header
    put32(z, 0x04034b50);
    put16(z, z64local ? 45 : 20);
    put16(z, 0);
    put16(z, static_cast<uint32_t>(m.method));
    put16(z, 0); put16(z, 0x21);  // time, date
    put32(z, crc);
    put32(z, z64local ? 0xFFFFFFFFu : static_cast<uint32_t>(payload.size()));
    put32(z, z64local ? 0xFFFFFFFFu : static_cast<uint32_t>(m.data.size()));
    put16(z, static_cast<uint32_t>(m.name.size()));
    put16(z, z64local ? 20 : 0);
    z.insert(z.end(), m.name.begin(), m.name.end());
    if (z64local) { put16(z, 1); put16(z, 16); put64(z, m.data.size()); put64(z, payload.size()); }
    z.insert(z.end(), payload.begin(), payload.end());
    // central directory entry
    put32(cd, 0x02014b50);
    put16(cd, 0x031e); put16(cd, z64local ? 45 : 20);
    put16(cd, 0);
    put16(cd, static_cast<uint32_t>(m.method));
    put16(cd, 0); put16(cd, 0x21);
    put32(cd, crc);
    put32(cd, z64cd ? 0xFFFFFFFFu : static_cast<uint32_t>(payload.size()));
    put32(cd, z64cd ? 0xFFFFFFFFu : static_cast<uint32_t>(m.data.size()));
    put16(cd, static_cast<uint32_t>(m.name.size()));
    put16(cd, z64cd ? 28 : 0);
    put16(cd, 0); put16(cd, 0); put16(cd, 0);
    put32(cd, 0x81a40000u);
    put32(cd, z64cd ? 0xFFFFFFFFu : static_cast<uint32_t>(offset));
    cd.insert(cd.end(), m.name.begin(), m.name.end());
    if (z64cd) { put16(cd, 1); put16(cd, 24); put64(cd, m.data.size()); put64(cd, payload.size()); put64(cd, offset); }
  }
  uint64_t cdOffset = z.size();
  z.insert(z.end(), cd.begin(), cd.end());
  const uint64_t n = members.size();
  if (mode == Zip64::kFull) {
    uint64_t z64 = z.size();
    put32(z, 0x06064b50); put64(z, 44); put16(z, 45); put16(z, 45); put32(z, 0); put32(z, 0);
    put64(z, n); put64(z, n); put64(z, cd.size()); put64(z, cdOffset);
    put32(z, 0x07064b50); put32(z, 0); put64(z, z64); put32(z, 1);
  }
  bool big = mode == Zip64::kFull;
  put32(z, 0x06054b50); put16(z, 0); put16(z, 0);
  put16(z, big ? 0xFFFF : static_cast<uint32_t>(n)); put16(z, big ? 0xFFFF : static_cast<uint32_t>(n));
  put32(z, big ? 0xFFFFFFFFu : static_cast<uint32_t>(cd.size()));
  put32(z, big ? 0xFFFFFFFFu : static_cast<uint32_t>(cdOffset));
  put16(z, static_cast<uint32_t>(comment.size()));
  z.insert(z.end(), comment.begin(), comment.end());
  return z;
}

inline void writeFile(const std::string& path, const Bytes& b) {
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) throw std::runtime_error("cannot write " + path);
  std::fwrite(b.data(), 1, b.size(), f);
  std::fclose(f);
}

}  // namespace npzw
