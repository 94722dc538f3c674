// NumPy .npy parsing and .npz (zip) reading.
//
// Zip: the end-of-central-directory record is found by scanning back from the end (it may be
// followed by a comment); a ZIP64 locator right before it leads to the ZIP64 EOCD. Members are
// taken from the central directory (offsets and sizes, ZIP64 extra field 0x0001 where a 32-bit
// field is 0xFFFFFFFF), never from local headers alone: numpy's savez forces ZIP64 local headers
// and pickled '|O' members would desynchronize a local-header walker. Stored (0) and deflate (8)
// members; CRC-32 checked. Every error is one line "<what>: reason".
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include <sys/stat.h>

#include "longmotion/npz.h"

namespace lm {
namespace {

// ------------------------------------------------------------------ little helpers

uint16_t rd16(const uint8_t* p) { return uint16_t(p[0] | (p[1] << 8)); }
uint32_t rd32(const uint8_t* p) {
  return uint32_t(p[0]) | (uint32_t(p[1]) << 8) | (uint32_t(p[2]) << 16) | (uint32_t(p[3]) << 24);
}
uint64_t rd64(const uint8_t* p) { return uint64_t(rd32(p)) | (uint64_t(rd32(p + 4)) << 32); }

uint32_t crc32(const uint8_t* data, size_t n) {
  static const struct Table {
    uint32_t t[256];
    Table() {
      for (uint32_t i = 0; i < 256; ++i) {
        uint32_t c = i;
        for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
        t[i] = c;
      }
    }
  } table;
  uint32_t c = 0xFFFFFFFFu;
  for (size_t i = 0; i < n; ++i) c = table.t[(c ^ data[i]) & 0xFF] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

std::string hex32(uint32_t v) {
  char b[16];
  std::snprintf(b, sizeof b, "0x%08x", v);
  return b;
}

// Printable, single-line version of a name taken from the file (for error messages).
std::string printable(const std::string& s) {
  std::string r;
  for (char c : s) r += (static_cast<unsigned char>(c) >= 32 && c != 127) ? c : '?';
  if (r.size() > 200) r = r.substr(0, 200) + "...";
  return r;
}

// ------------------------------------------------------------------ .npy header

struct NpyHeader {
  std::string descr;
  bool fortran = false;
  std::vector<int64_t> shape;
  size_t dataOffset = 0;
};

// Minimal parser for the Python dict literal numpy writes, e.g.
//   {'descr': '<f4', 'fortran_order': False, 'shape': (3, 4), }
class DictParser {
 public:
  DictParser(const std::string& s, const std::string& what) : s_(s), what_(what) {}

  NpyHeader parse() {
    NpyHeader h;
    bool haveDescr = false, haveOrder = false, haveShape = false;
    expect('{');
    for (;;) {
      ws();
      if (peek() == '}') { ++i_; break; }
      std::string key = str();
      ws();
      expect(':');
      ws();
      if (key == "descr") {
        if (peek() == '[') fail("structured dtypes are not supported");
        h.descr = str();
        haveDescr = true;
      } else if (key == "fortran_order") {
        h.fortran = boolean();
        haveOrder = true;
      } else if (key == "shape") {
        h.shape = tuple();
        haveShape = true;
      } else {
        fail("unexpected header key '" + printable(key) + "'");
      }
      ws();
      if (peek() == ',') { ++i_; continue; }
      ws();
      if (peek() == '}') { ++i_; break; }
      fail("malformed header dict");
    }
    if (!haveDescr || !haveOrder || !haveShape)
      fail("header lacks 'descr', 'fortran_order' or 'shape'");
    return h;
  }

 private:
  const std::string& s_;
  const std::string& what_;
  size_t i_ = 0;

  [[noreturn]] void fail(const std::string& r) const { throw Error(what_ + ": bad .npy header: " + r); }
  char peek() const { return i_ < s_.size() ? s_[i_] : '\0'; }
  void ws() { while (i_ < s_.size() && (s_[i_] == ' ' || s_[i_] == '\t' || s_[i_] == '\n')) ++i_; }
  void expect(char c) {
    ws();
    if (peek() != c) fail(std::string("expected '") + c + "'");
    ++i_;
  }
  std::string str() {
    char q = peek();
    if (q != '\'' && q != '"') fail("expected a quoted string");
    size_t end = s_.find(q, i_ + 1);
    if (end == std::string::npos) fail("unterminated string");
    std::string r = s_.substr(i_ + 1, end - i_ - 1);
    i_ = end + 1;
    return r;
  }
  bool boolean() {
    if (s_.compare(i_, 4, "True") == 0) { i_ += 4; return true; }
    if (s_.compare(i_, 5, "False") == 0) { i_ += 5; return false; }
    fail("fortran_order is not True or False");
  }
  std::vector<int64_t> tuple() {
    std::vector<int64_t> r;
    expect('(');
    for (;;) {
      ws();
      if (peek() == ')') { ++i_; break; }
      if (peek() < '0' || peek() > '9') fail("shape is not a tuple of non-negative integers");
      int64_t v = 0;
      while (peek() >= '0' && peek() <= '9') {
        if (v > (std::numeric_limits<int64_t>::max() - 9) / 10) fail("shape dimension too large");
        v = v * 10 + (s_[i_++] - '0');
      }
      if (peek() == 'L') ++i_;  // Python 2 long suffix
      r.push_back(v);
      if (r.size() > 32) fail("too many dimensions");
      ws();
      if (peek() == ',') { ++i_; continue; }
      ws();
      if (peek() == ')') { ++i_; break; }
      fail("malformed shape tuple");
    }
    return r;
  }
};

NpyHeader parseNpyHeader(const uint8_t* data, size_t size, const std::string& what) {
  static const uint8_t magic[6] = {0x93, 'N', 'U', 'M', 'P', 'Y'};
  if (size < 10 || std::memcmp(data, magic, 6) != 0) throw Error(what + ": not a .npy array (bad magic)");
  int major = data[6];
  size_t hlen, hstart;
  if (major == 1) {
    hlen = rd16(data + 8);
    hstart = 10;
  } else if (major == 2 || major == 3) {
    if (size < 12) throw Error(what + ": truncated .npy header");
    hlen = rd32(data + 8);
    hstart = 12;
  } else {
    throw Error(what + ": unsupported .npy version " + std::to_string(major) + "." + std::to_string(data[7]));
  }
  if (hlen > size - hstart) throw Error(what + ": truncated .npy header");
  std::string text(reinterpret_cast<const char*>(data + hstart), hlen);
  NpyHeader h = DictParser(text, what).parse();
  h.dataOffset = hstart + hlen;
  return h;
}

struct Dtype {
  char kind;  // 'f', 'i', 'u', 'b', 'O'
  int bytes;
  bool bigEndian;
};

Dtype parseDescr(const std::string& d, const std::string& what) {
  auto bad = [&]() -> Error { return Error(what + ": unsupported dtype '" + printable(d) + "'"); };
  if (d.size() < 2) throw bad();
  char order = d[0];
  if (order != '<' && order != '>' && order != '|' && order != '=') throw bad();
  Dtype t{d[1], 0, order == '>'};
  if (t.kind == 'O') {
    if (d.size() != 2 && d != "|O8" && d != "<O8") throw bad();  // pointers
    t.bytes = 0;
    return t;
  }
  std::string n = d.substr(2);
  if (n == "1") t.bytes = 1;
  else if (n == "2") t.bytes = 2;
  else if (n == "4") t.bytes = 4;
  else if (n == "8") t.bytes = 8;
  else throw bad();
  switch (t.kind) {
    case 'f': if (t.bytes < 4) throw bad(); break;
    case 'i': case 'u': break;
    case 'b': if (t.bytes != 1) throw bad(); break;
    default: throw bad();
  }
  if (t.bytes > 1 && order == '|') throw bad();
  return t;
}

double convertOne(const uint8_t* p, const Dtype& t) {
  uint8_t b[8];
  if (t.bigEndian) {
    for (int k = 0; k < t.bytes; ++k) b[k] = p[t.bytes - 1 - k];
  } else {
    std::memcpy(b, p, static_cast<size_t>(t.bytes));
  }
  // little-endian host assumed (x86-64 and wasm32 both are)
  switch (t.kind) {
    case 'f':
      if (t.bytes == 4) { float f; std::memcpy(&f, b, 4); return f; }
      { double f; std::memcpy(&f, b, 8); return f; }
    case 'b': return b[0] ? 1.0 : 0.0;
    case 'u':
      switch (t.bytes) {
        case 1: return b[0];
        case 2: { uint16_t v; std::memcpy(&v, b, 2); return v; }
        case 4: { uint32_t v; std::memcpy(&v, b, 4); return v; }
        default: { uint64_t v; std::memcpy(&v, b, 8); return static_cast<double>(v); }
      }
    default:  // 'i'
      switch (t.bytes) {
        case 1: { int8_t v; std::memcpy(&v, b, 1); return v; }
        case 2: { int16_t v; std::memcpy(&v, b, 2); return v; }
        case 4: { int32_t v; std::memcpy(&v, b, 4); return v; }
        default: { int64_t v; std::memcpy(&v, b, 8); return static_cast<double>(v); }
      }
  }
}

// ------------------------------------------------------------------ zip

struct ZipEntry {
  std::string name;
  uint16_t flags = 0, method = 0;
  uint32_t crc = 0;
  uint64_t csize = 0, usize = 0, offset = 0;
};

std::vector<ZipEntry> readCentralDirectory(const uint8_t* z, size_t n, const std::string& what) {
  if (n < 22) throw Error(what + ": not a zip file (too short)");
  // EOCD: scan back over at most the maximal comment length
  size_t eocd = std::string::npos;
  size_t lowest = n >= 22 + 65535 ? n - 22 - 65535 : 0;
  for (size_t p = n - 22 + 1; p-- > lowest;) {
    if (rd32(z + p) == 0x06054b50u && p + 22 + rd16(z + p + 20) <= n) { eocd = p; break; }
  }
  if (eocd == std::string::npos) throw Error(what + ": not a zip file (no end-of-central-directory record)");
  const uint8_t* e = z + eocd;
  uint64_t diskNo = rd16(e + 4), cdDisk = rd16(e + 6), entriesDisk = rd16(e + 8), entries = rd16(e + 10);
  uint64_t cdSize = rd32(e + 12), cdOffset = rd32(e + 16);
  if (eocd >= 20 && rd32(z + eocd - 20) == 0x07064b50u) {
    uint64_t z64 = rd64(z + eocd - 20 + 8);
    if (z64 > n || n - z64 < 56 || rd32(z + z64) != 0x06064b50u)
      throw Error(what + ": corrupt zip (bad ZIP64 end-of-central-directory record)");
    const uint8_t* r = z + z64;
    diskNo = rd32(r + 16);
    cdDisk = rd32(r + 20);
    entriesDisk = rd64(r + 24);
    entries = rd64(r + 32);
    cdSize = rd64(r + 40);
    cdOffset = rd64(r + 48);
  } else if (entries == 0xFFFF || cdSize == 0xFFFFFFFFu || cdOffset == 0xFFFFFFFFu) {
    throw Error(what + ": corrupt zip (ZIP64 sizes without a ZIP64 locator)");
  }
  if (diskNo != 0 || cdDisk != 0 || entriesDisk != entries)
    throw Error(what + ": multi-disk zip archives are not supported");
  if (cdOffset > n || cdSize > n - cdOffset) throw Error(what + ": truncated zip (central directory past end of file)");
  if (entries > cdSize / 46 + 1) throw Error(what + ": corrupt zip (implausible entry count)");

  std::vector<ZipEntry> out;
  out.reserve(static_cast<size_t>(entries));
  size_t p = static_cast<size_t>(cdOffset), end = static_cast<size_t>(cdOffset + cdSize);
  for (uint64_t k = 0; k < entries; ++k) {
    if (end - p < 46 || rd32(z + p) != 0x02014b50u)
      throw Error(what + ": corrupt zip (bad central directory entry " + std::to_string(k) + ")");
    const uint8_t* c = z + p;
    ZipEntry ze;
    ze.flags = rd16(c + 8);
    ze.method = rd16(c + 10);
    ze.crc = rd32(c + 16);
    ze.csize = rd32(c + 20);
    ze.usize = rd32(c + 24);
    size_t nameLen = rd16(c + 28), extraLen = rd16(c + 30), commentLen = rd16(c + 32);
    uint32_t disk = rd16(c + 34);
    ze.offset = rd32(c + 42);
    if (end - p - 46 < nameLen + extraLen + commentLen)
      throw Error(what + ": corrupt zip (central directory entry " + std::to_string(k) + " overruns)");
    ze.name.assign(reinterpret_cast<const char*>(c + 46), nameLen);
    // ZIP64 extended information: the 64-bit values, in this order, for each 32-bit field
    // that holds 0xFFFFFFFF (disk start 0xFFFF).
    const uint8_t* x = c + 46 + nameLen;
    size_t xp = 0;
    while (xp + 4 <= extraLen) {
      uint16_t id = rd16(x + xp), len = rd16(x + xp + 2);
      if (xp + 4 + len > extraLen) throw Error(what + ": " + printable(ze.name) + ": corrupt zip extra field");
      if (id == 0x0001) {
        const uint8_t* f = x + xp + 4;
        size_t q = 0;
        auto take = [&](uint64_t& v) {
          if (q + 8 > len) throw Error(what + ": " + printable(ze.name) + ": corrupt ZIP64 extra field");
          v = rd64(f + q);
          q += 8;
        };
        if (ze.usize == 0xFFFFFFFFu) take(ze.usize);
        if (ze.csize == 0xFFFFFFFFu) take(ze.csize);
        if (ze.offset == 0xFFFFFFFFu) take(ze.offset);
        if (disk == 0xFFFF) {
          if (q + 4 > len) throw Error(what + ": " + printable(ze.name) + ": corrupt ZIP64 extra field");
          disk = rd32(f + q);
        }
      }
      xp += 4 + size_t(len);
    }
    if (ze.usize == 0xFFFFFFFFu || ze.csize == 0xFFFFFFFFu || ze.offset == 0xFFFFFFFFu)
      throw Error(what + ": " + printable(ze.name) + ": ZIP64 sizes without a ZIP64 extra field");
    if (disk != 0) throw Error(what + ": multi-disk zip archives are not supported");
    out.push_back(std::move(ze));
    p += 46 + nameLen + extraLen + commentLen;
  }
  return out;
}

// The member's bytes (decompressed, CRC-checked).
std::vector<uint8_t> extract(const uint8_t* z, size_t n, const ZipEntry& ze, const std::string& what) {
  const std::string w = what + ": " + printable(ze.name);
  if (ze.flags & 1) throw Error(w + ": encrypted zip members are not supported");
  if (ze.offset > n || n - ze.offset < 30 || rd32(z + ze.offset) != 0x04034b50u)
    throw Error(w + ": corrupt zip (bad local header)");
  const uint8_t* l = z + ze.offset;
  uint64_t start = ze.offset + 30 + uint64_t(rd16(l + 26)) + rd16(l + 28);
  if (start > n || ze.csize > n - start) throw Error(w + ": truncated zip (member data past end of file)");
  const uint8_t* d = z + start;
  std::vector<uint8_t> out;
  if (ze.method == 0) {
    if (ze.csize != ze.usize) throw Error(w + ": corrupt zip (stored member with different sizes)");
    out.assign(d, d + ze.csize);
  } else if (ze.method == 8) {
    if (ze.usize > (uint64_t(1) << 40)) throw Error(w + ": member too large");
    out = inflateRaw(d, static_cast<size_t>(ze.csize), static_cast<long long>(ze.usize), w);
  } else {
    throw Error(w + ": unsupported zip compression method " + std::to_string(ze.method) +
                " (only stored and deflate)");
  }
  uint32_t c = crc32(out.data(), out.size());
  if (c != ze.crc) throw Error(w + ": CRC-32 mismatch (stored " + hex32(ze.crc) + ", computed " + hex32(c) + ")");
  return out;
}

}  // namespace

int64_t NpyArray::size() const {
  int64_t s = 1;
  for (int64_t d : shape) s *= d;
  return s;
}

NpyArray parseNpy(const uint8_t* data, size_t size, const std::string& what) {
  NpyHeader h = parseNpyHeader(data, size, what);
  Dtype t = parseDescr(h.descr, what);
  if (t.kind == 'O') throw Error(what + ": object arrays ('" + printable(h.descr) + "', pickled) are not supported");
  uint64_t count = 1;
  for (int64_t d : h.shape) {
    if (d != 0 && count > std::numeric_limits<uint64_t>::max() / 8 / static_cast<uint64_t>(d))
      throw Error(what + ": array too large");
    count *= static_cast<uint64_t>(d);
  }
  uint64_t bytes = count * static_cast<uint64_t>(t.bytes);
  if (bytes > size - h.dataOffset)
    throw Error(what + ": truncated .npy data (" + std::to_string(size - h.dataOffset) + " bytes, shape needs " +
                std::to_string(bytes) + ")");
  NpyArray a;
  a.shape = h.shape;
  a.dtype = h.descr;
  a.data.resize(static_cast<size_t>(count));
  const uint8_t* p = data + h.dataOffset;
  const size_t nb = static_cast<size_t>(t.bytes);
  if (!h.fortran || h.shape.size() < 2) {
    for (size_t i = 0; i < count; ++i) a.data[i] = convertOne(p + i * nb, t);
  } else if (count > 0) {
    // Fortran (column-major) → C order: walk C order with an odometer, tracking the
    // column-major source index.
    const size_t nd = h.shape.size();
    std::vector<uint64_t> fstride(nd), idx(nd, 0);
    uint64_t s = 1;
    for (size_t k = 0; k < nd; ++k) { fstride[k] = s; s *= static_cast<uint64_t>(h.shape[k]); }
    uint64_t src = 0;
    for (size_t i = 0; i < count; ++i) {
      a.data[i] = convertOne(p + src * nb, t);
      for (size_t k = nd; k-- > 0;) {
        if (++idx[k] < static_cast<uint64_t>(h.shape[k])) { src += fstride[k]; break; }
        src -= fstride[k] * (idx[k] - 1);
        idx[k] = 0;
      }
    }
  }
  return a;
}

std::map<std::string, NpyArray> readNpzBytes(const std::vector<uint8_t>& bytes, const std::string& what) {
  const uint8_t* z = bytes.data();
  const size_t n = bytes.size();
  std::vector<ZipEntry> entries = readCentralDirectory(z, n, what);
  std::map<std::string, NpyArray> out;
  for (const ZipEntry& ze : entries) {
    if (ze.name.empty() || ze.name.back() == '/') continue;  // directories
    const std::string suffix = ".npy";
    if (ze.name.size() <= suffix.size() || ze.name.compare(ze.name.size() - suffix.size(), suffix.size(), suffix) != 0)
      continue;  // not an array member
    const std::string key = ze.name.substr(0, ze.name.size() - suffix.size());
    const std::string w = what + ": " + printable(ze.name);
    std::vector<uint8_t> member = extract(z, n, ze, what);
    NpyHeader h = parseNpyHeader(member.data(), member.size(), w);
    if (parseDescr(h.descr, w).kind == 'O') continue;  // pickled object member: skipped
    if (out.count(key)) throw Error(w + ": duplicate member");
    out.emplace(key, parseNpy(member.data(), member.size(), w));
  }
  return out;
}

std::map<std::string, NpyArray> readNpz(const std::string& path) {
  struct stat st;
  if (::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) throw Error(path + ": not a regular file");
  std::ifstream f(path, std::ios::binary);
  if (!f) throw Error(path + ": cannot open file");
  f.seekg(0, std::ios::end);
  std::streamoff len = f.tellg();
  if (len < 0) throw Error(path + ": cannot read file");
  if (len > (std::streamoff(1) << 31)) throw Error(path + ": larger than 2 GiB");
  f.seekg(0, std::ios::beg);
  std::vector<uint8_t> bytes(static_cast<size_t>(len));
  if (len > 0 && !f.read(reinterpret_cast<char*>(bytes.data()), len)) throw Error(path + ": cannot read file");
  return readNpzBytes(bytes, path);
}

}  // namespace lm
