// Raw DEFLATE decoder (RFC 1951): stored, fixed-Huffman and dynamic-Huffman blocks.
//
// Own code because the WebAssembly build has no zlib. Written for robustness rather than peak
// speed: every read is bounds-checked, every code table is validated (over-subscribed or
// incomplete codes are rejected, except the single-code distance tree RFC 1951 allows), back
// references may not reach before the start of the output, and the output is limited to
// expectedSize (when given) or kMaxInflateOutput.
#include <algorithm>
#include <cstring>
#include <string>
#include <vector>

#include "longmotion/npz.h"

namespace lm {
namespace {

constexpr size_t kMaxInflateOutput = size_t(1) << 31;  // 2 GiB hard limit without an expected size
constexpr int kMaxBits = 15;

struct BitReader {
  const uint8_t* data;
  size_t size;
  size_t pos = 0;       // next byte to load into the bit buffer
  uint64_t buf = 0;     // bit buffer, LSB first
  int count = 0;        // valid bits in buf
  const std::string& what;

  BitReader(const uint8_t* d, size_t n, const std::string& w) : data(d), size(n), what(w) {}

  [[noreturn]] void fail(const char* reason) const { throw Error(what + ": " + reason); }

  // Ensures at least n (≤ 32) bits are buffered; throws if the stream ends first.
  void need(int n) {
    while (count < n) {
      if (pos >= size) fail("corrupt deflate stream (unexpected end of data)");
      buf |= uint64_t(data[pos++]) << count;
      count += 8;
    }
  }
  // Buffers as many bits as available up to 32 without failing (for Huffman peeking).
  void fill() {
    while (count <= 56 && pos < size) {
      buf |= uint64_t(data[pos++]) << count;
      count += 8;
    }
  }
  uint32_t bits(int n) {
    if (n == 0) return 0;
    need(n);
    uint32_t v = uint32_t(buf & ((uint64_t(1) << n) - 1));
    buf >>= n;
    count -= n;
    return v;
  }
  void alignToByte() {
    int drop = count & 7;
    buf >>= drop;
    count -= drop;
  }
};

// Canonical Huffman decoding table: counts per length and symbols sorted by code (zlib's
// "puff" scheme), plus a direct lookup for codes up to kFastBits.
struct Huffman {
  static constexpr int kFastBits = 9;
  int16_t count[kMaxBits + 1] = {};
  std::vector<int16_t> symbol;
  // fast[i] for the next kFastBits bits (LSB-first): (symbol << 4) | length, or -1 if longer.
  int32_t fast[1 << kFastBits];
  bool empty = true;

  // Builds from code lengths. Returns false for an over-subscribed set, or an incomplete one.
  // Incomplete sets: kSingle accepts only a single code of length 1 (as zlib does for the
  // literal/length and distance codes), kAny accepts any (the fixed distance code).
  enum Incomplete { kStrict, kSingle, kAny };
  bool build(const uint8_t* lengths, int n, Incomplete allowIncomplete) {
    std::memset(count, 0, sizeof count);
    for (int i = 0; i < n; ++i) count[lengths[i]]++;
    symbol.assign(static_cast<size_t>(n), 0);
    for (int i = 0; i < (1 << kFastBits); ++i) fast[i] = -1;
    empty = count[0] == n;
    if (empty) return true;  // no codes: valid only if never used (checked at decode)
    int left = 1;
    for (int len = 1; len <= kMaxBits; ++len) {
      left <<= 1;
      left -= count[len];
      if (left < 0) return false;  // over-subscribed
    }
    if (left > 0) {
      // incomplete: allowed only for a single code of length 1
      int nonzero = n - count[0];
      bool ok = allowIncomplete == kAny ||
                (allowIncomplete == kSingle && nonzero == 1 && count[1] == 1);
      if (!ok) return false;
    }
    int16_t offs[kMaxBits + 2];
    offs[1] = 0;
    for (int len = 1; len <= kMaxBits; ++len) offs[len + 1] = int16_t(offs[len] + count[len]);
    for (int i = 0; i < n; ++i)
      if (lengths[i]) symbol[static_cast<size_t>(offs[lengths[i]]++)] = int16_t(i);
    // Fast table: assign canonical codes and fill all entries whose low bits match.
    int code = 0, idx = 0;
    for (int len = 1; len <= kMaxBits; ++len) {
      for (int k = 0; k < count[len]; ++k, ++idx, ++code) {
        if (len > kFastBits) continue;
        // reverse the len-bit code (Huffman codes are sent MSB first)
        int rev = 0;
        for (int b = 0; b < len; ++b) rev |= ((code >> b) & 1) << (len - 1 - b);
        for (int fill = rev; fill < (1 << kFastBits); fill += (1 << len))
          fast[fill] = (int32_t(symbol[static_cast<size_t>(idx)]) << 4) | len;
      }
      code <<= 1;
    }
    return true;
  }

  int decode(BitReader& br) const {
    if (empty) br.fail("corrupt deflate stream (symbol from an empty code)");
    br.fill();
    if (br.count > 0) {
      int32_t e = fast[br.buf & ((1u << kFastBits) - 1)];
      if (e >= 0 && (e & 15) <= br.count) {
        br.buf >>= (e & 15);
        br.count -= (e & 15);
        return e >> 4;
      }
    }
    // slow path: bit by bit (codes longer than kFastBits, or near the end of the data)
    int code = 0, first = 0, index = 0;
    for (int len = 1; len <= kMaxBits; ++len) {
      code |= int(br.bits(1));
      int c = count[len];
      if (code - c < first) return symbol[static_cast<size_t>(index + (code - first))];
      index += c;
      first += c;
      first <<= 1;
      code <<= 1;
    }
    br.fail("corrupt deflate stream (invalid Huffman code)");
  }
};

const uint16_t kLenBase[29] = {3,  4,  5,  6,  7,  8,  9,  10, 11,  13,  15,  17,  19,  23, 27,
                               31, 35, 43, 51, 59, 67, 83, 99, 115, 131, 163, 195, 227, 258};
const uint8_t kLenExtra[29] = {0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2,
                               2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0};
const uint16_t kDistBase[30] = {1,    2,    3,    4,    5,    7,     9,     13,    17,  25,
                                33,   49,   65,   97,   129,  193,   257,   385,   513, 769,
                                1025, 1537, 2049, 3073, 4097, 6145, 8193, 12289, 16385, 24577};
const uint8_t kDistExtra[30] = {0, 0, 0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6,
                                6, 7, 7, 8, 8, 9, 9, 10, 10, 11, 11, 12, 12, 13, 13};

class Inflater {
 public:
  Inflater(const uint8_t* data, size_t size, long long expected, const std::string& what)
      : br_(data, size, what), what_(what),
        limit_(expected >= 0 ? static_cast<size_t>(expected) : kMaxInflateOutput) {
    // never trust a size claim for the allocation: deflate expands at most 1032:1
    if (expected >= 0) out_.reserve(std::min(static_cast<size_t>(expected), size * 1032 + 1024));
  }

  std::vector<uint8_t> run() {
    bool last = false;
    while (!last) {
      last = br_.bits(1) != 0;
      uint32_t type = br_.bits(2);
      if (type == 0) stored();
      else if (type == 1) fixedBlock();
      else if (type == 2) dynamicBlock();
      else fail("corrupt deflate stream (invalid block type 3)");
    }
    return std::move(out_);
  }

 private:
  BitReader br_;
  const std::string& what_;
  size_t limit_;
  std::vector<uint8_t> out_;

  [[noreturn]] void fail(const std::string& reason) const { throw Error(what_ + ": " + reason); }

  void checkRoom(size_t n) {
    if (n > limit_ - out_.size())
      fail(limit_ == kMaxInflateOutput ? "deflate output exceeds the size limit"
                                       : "deflate output larger than the expected size " +
                                             std::to_string(limit_));
  }

  void stored() {
    br_.alignToByte();
    uint32_t len = br_.bits(16), nlen = br_.bits(16);
    if ((len ^ 0xFFFFu) != nlen) fail("corrupt deflate stream (stored block length check failed)");
    checkRoom(len);
    // drain whole bytes still in the bit buffer first
    while (len > 0 && br_.count >= 8) {
      out_.push_back(uint8_t(br_.buf & 0xFF));
      br_.buf >>= 8;
      br_.count -= 8;
      --len;
    }
    if (len > br_.size - br_.pos) fail("corrupt deflate stream (stored block past end of data)");
    out_.insert(out_.end(), br_.data + br_.pos, br_.data + br_.pos + len);
    br_.pos += len;
  }

  void fixedBlock() {
    struct Fixed {
      Huffman lit, dist;
      Fixed() {
        uint8_t l[288];
        int i = 0;
        for (; i < 144; ++i) l[i] = 8;
        for (; i < 256; ++i) l[i] = 9;
        for (; i < 280; ++i) l[i] = 7;
        for (; i < 288; ++i) l[i] = 8;
        lit.build(l, 288, Huffman::kStrict);
        uint8_t d[30];
        for (int k = 0; k < 30; ++k) d[k] = 5;
        dist.build(d, 30, Huffman::kAny);  // 30 of 32 codes: incomplete by design
      }
    };
    static const Fixed fixed;  // thread-safe one-time init; read-only afterwards
    codes(fixed.lit, fixed.dist);
  }

  void dynamicBlock() {
    int hlit = int(br_.bits(5)) + 257, hdist = int(br_.bits(5)) + 1, hclen = int(br_.bits(4)) + 4;
    if (hlit > 286 || hdist > 30) fail("corrupt deflate stream (too many length or distance codes)");
    static const uint8_t order[19] = {16, 17, 18, 0, 8, 7, 9, 6, 10, 5, 11, 4, 12, 3, 13, 2, 14, 1, 15};
    uint8_t clen[19] = {};
    for (int i = 0; i < hclen; ++i) clen[order[i]] = uint8_t(br_.bits(3));
    Huffman cl;
    if (!cl.build(clen, 19, Huffman::kStrict) || cl.empty)
      fail("corrupt deflate stream (invalid code length code)");
    uint8_t lengths[286 + 30] = {};
    int n = 0;
    while (n < hlit + hdist) {
      int sym = cl.decode(br_);
      if (sym < 16) {
        lengths[n++] = uint8_t(sym);
        continue;
      }
      int rep = 0;
      uint8_t val = 0;
      if (sym == 16) {
        if (n == 0) fail("corrupt deflate stream (repeat with no previous length)");
        val = lengths[n - 1];
        rep = 3 + int(br_.bits(2));
      } else if (sym == 17) {
        rep = 3 + int(br_.bits(3));
      } else {
        rep = 11 + int(br_.bits(7));
      }
      if (n + rep > hlit + hdist) fail("corrupt deflate stream (code lengths overflow)");
      while (rep--) lengths[n++] = val;
    }
    if (lengths[256] == 0) fail("corrupt deflate stream (no end-of-block code)");
    Huffman lit, dist;
    if (!lit.build(lengths, hlit, Huffman::kSingle)) fail("corrupt deflate stream (invalid literal/length code)");
    if (!dist.build(lengths + hlit, hdist, Huffman::kSingle)) fail("corrupt deflate stream (invalid distance code)");
    codes(lit, dist);
  }

  void codes(const Huffman& lit, const Huffman& dist) {
    for (;;) {
      int sym = lit.decode(br_);
      if (sym < 256) {
        checkRoom(1);
        out_.push_back(uint8_t(sym));
      } else if (sym == 256) {
        return;
      } else {
        sym -= 257;
        if (sym >= 29) fail("corrupt deflate stream (invalid length symbol)");
        size_t len = kLenBase[sym] + br_.bits(kLenExtra[sym]);
        int ds = dist.decode(br_);
        if (ds >= 30) fail("corrupt deflate stream (invalid distance symbol)");
        size_t d = kDistBase[ds] + br_.bits(kDistExtra[ds]);
        if (d > out_.size()) fail("corrupt deflate stream (distance too far back)");
        checkRoom(len);
        size_t from = out_.size() - d;
        for (size_t k = 0; k < len; ++k) out_.push_back(out_[from + k]);
      }
    }
  }
};

}  // namespace

std::vector<uint8_t> inflateRaw(const uint8_t* data, size_t size, long long expectedSize,
                                const std::string& what) {
  if (!data && size) throw Error(what + ": null input");
  if (expectedSize >= 0 && static_cast<unsigned long long>(expectedSize) / 1032 > size + 1)
    throw Error(what + ": corrupt deflate stream (" + std::to_string(size) + " bytes cannot expand to " +
                std::to_string(expectedSize) + ")");
  Inflater inf(data, size, expectedSize, what);
  std::vector<uint8_t> out = inf.run();
  if (expectedSize >= 0 && out.size() != static_cast<size_t>(expectedSize))
    throw Error(what + ": deflate output is " + std::to_string(out.size()) + " bytes, expected " +
                std::to_string(expectedSize));
  return out;
}

}  // namespace lm
