// Raw inflate against zlib, .npy parsing and .npz reading on files written by the test itself.
#define BOOST_TEST_MODULE npz
#include <boost/test/unit_test.hpp>

#include <cmath>
#include <cstdio>
#include <random>

#include "error_of.h"
#include "longmotion/npz.h"
#include "npz_writer.h"

using npzw::Bytes;

namespace {

Bytes randomBytes(size_t n, uint32_t seed) {
  std::mt19937 g(seed);
  Bytes b(n);
  for (auto& x : b) x = uint8_t(g());
  return b;
}

// Compressible data: words from a small vocabulary, runs, and a slowly varying float ramp.
Bytes structuredBytes(size_t n, uint32_t seed) {
  std::mt19937 g(seed);
  static const char* words[] = {"pelvis ", "left_hip ", "spine1 ", "shapedirs ", "posedirs ", "\n", "0.000 "};
  Bytes b;
  while (b.size() < n) {
    uint32_t r = g() % 10;
    if (r < 6) {
      const char* w = words[g() % 7];
      b.insert(b.end(), w, w + std::strlen(w));
    } else if (r < 8) {
      b.insert(b.end(), 1 + g() % 300, uint8_t(g()));
    } else {
      float f = float(b.size()) * 0.001f;
      const uint8_t* p = reinterpret_cast<const uint8_t*>(&f);
      b.insert(b.end(), p, p + 4);
    }
  }
  b.resize(n);
  return b;
}

bool throwsLmError(const Bytes& in, long long expected) {
  try {
    lm::inflateRaw(in.data(), in.size(), expected, "stream");
  } catch (const lm::Error& e) {
    std::string w = e.what();
    BOOST_CHECK(w.rfind("stream: ", 0) == 0);
    BOOST_CHECK(w.find('\n') == std::string::npos);
    return true;
  }
  return false;
}

using testing_errors::errorOf;

// LSB-first bit writer for hand-made deflate streams; Huffman codes are written MSB first.
struct BitWriter {
  Bytes out;
  uint32_t acc = 0;
  int n = 0;
  void bits(uint32_t v, int count) {
    for (int i = 0; i < count; ++i) {
      acc |= ((v >> i) & 1u) << n;
      if (++n == 8) { out.push_back(uint8_t(acc)); acc = 0; n = 0; }
    }
  }
  void code(uint32_t c, int len) {
    for (int i = len - 1; i >= 0; --i) bits((c >> i) & 1u, 1);
  }
  Bytes done() { if (n) out.push_back(uint8_t(acc)); return out; }
};

std::string tmpPath(const std::string& name) { return std::string(LM_BINARY_DIR) + "/test_npz_" + name; }

}  // namespace

BOOST_AUTO_TEST_SUITE(inflate_raw)

BOOST_AUTO_TEST_CASE(matches_zlib_levels_and_strategies) {
  const int strategies[] = {Z_DEFAULT_STRATEGY, Z_FILTERED, Z_HUFFMAN_ONLY, Z_RLE, Z_FIXED};
  const size_t sizes[] = {0, 1, 2, 17, 258, 1000, 65535, 65536, 70000, 300000};
  int cases = 0;
  for (size_t n : sizes) {
    for (int kind = 0; kind < 2; ++kind) {
      Bytes in = kind == 0 ? randomBytes(n, uint32_t(n + 1)) : structuredBytes(n, uint32_t(n + 7));
      for (int level : {0, 1, 6, 9}) {
        for (int st : strategies) {
          if (level == 0 && st != Z_DEFAULT_STRATEGY) continue;
          Bytes z = npzw::deflateRaw(in, level, st);
          Bytes out = lm::inflateRaw(z.data(), z.size(), static_cast<long long>(n), "zlib");
          BOOST_REQUIRE_MESSAGE(out == in, "mismatch n=" << n << " kind=" << kind << " level=" << level << " strategy=" << st);
          Bytes out2 = lm::inflateRaw(z.data(), z.size(), -1, "zlib");  // no expected size
          BOOST_REQUIRE(out2 == in);
          ++cases;
        }
      }
    }
  }
  BOOST_TEST_MESSAGE("inflate matched zlib in " << cases << " cases");
}

BOOST_AUTO_TEST_CASE(many_small_blocks) {
  // memLevel 1 makes zlib emit many small dynamic blocks; long distances near 32 KiB.
  Bytes in = structuredBytes(200000, 3);
  Bytes tail(in.begin(), in.begin() + 5000);
  in.insert(in.end(), 30000, uint8_t('x'));
  in.insert(in.end(), tail.begin(), tail.end());  // a match ~32 KiB back
  for (int level : {1, 9}) {
    Bytes z = npzw::deflateRaw(in, level, Z_DEFAULT_STRATEGY, 1);
    BOOST_CHECK(lm::inflateRaw(z.data(), z.size(), static_cast<long long>(in.size()), "blocks") == in);
  }
}

BOOST_AUTO_TEST_CASE(hand_made_blocks) {
  // fixed block: literals 'a','b' then a match (length 4, distance 2) then end of block → "ababab"
  BitWriter w;
  w.bits(1, 1); w.bits(1, 2);           // BFINAL, BTYPE=01
  w.code(0x30 + 'a', 8); w.code(0x30 + 'b', 8);
  w.code(2, 7);                         // symbol 258: length 4
  w.code(1, 5);                         // distance symbol 1: distance 2
  w.code(0, 7);                         // end of block
  Bytes s = w.done();
  Bytes out = lm::inflateRaw(s.data(), s.size(), 6, "fixed");
  BOOST_CHECK_EQUAL(std::string(out.begin(), out.end()), "ababab");

  // empty stored final block
  Bytes stored = {0x01, 0x00, 0x00, 0xFF, 0xFF};
  BOOST_CHECK(lm::inflateRaw(stored.data(), stored.size(), 0, "stored").empty());
}

BOOST_AUTO_TEST_CASE(corrupt_streams_fail_cleanly) {
  // reserved block type 3
  Bytes bt3 = {0x07, 0x00};
  BOOST_CHECK(throwsLmError(bt3, -1));
  BOOST_CHECK(errorOf([&] { lm::inflateRaw(bt3.data(), bt3.size(), -1, "s"); }).find("block type") != std::string::npos);
  // stored block with LEN/NLEN mismatch
  Bytes bad = {0x01, 0x05, 0x00, 0x00, 0x00, 'h', 'e', 'l', 'l', 'o'};
  BOOST_CHECK(throwsLmError(bad, -1));
  // stored block longer than the data
  Bytes shortStored = {0x01, 0x05, 0x00, 0xFA, 0xFF, 'h', 'e'};
  BOOST_CHECK(throwsLmError(shortStored, -1));
  // distance before the start of the output: a match first thing in a fixed block
  {
    BitWriter w;
    w.bits(1, 1); w.bits(1, 2);
    w.code(1, 7);  // symbol 257: length 3
    w.code(0, 5);  // distance 1, but nothing has been written
    w.code(0, 7);
    Bytes s = w.done();
    BOOST_CHECK(throwsLmError(s, -1));
    BOOST_CHECK(errorOf([&] { lm::inflateRaw(s.data(), s.size(), -1, "s"); }).find("distance too far") != std::string::npos);
  }
  // empty input
  BOOST_CHECK(throwsLmError(Bytes{}, -1));

  Bytes in = structuredBytes(50000, 11);
  Bytes z = npzw::deflateRaw(in, 9);
  // output larger / smaller than expected
  BOOST_CHECK(throwsLmError(z, 1000));
  BOOST_CHECK(errorOf([&] { lm::inflateRaw(z.data(), z.size(), 1000, "s"); }).find("expected size") != std::string::npos);
  BOOST_CHECK(throwsLmError(z, 60000));
  // a size claim beyond deflate's 1032:1 ratio is rejected before allocating
  BOOST_CHECK(throwsLmError(z, 1LL << 50));
  BOOST_CHECK(errorOf([&] { lm::inflateRaw(z.data(), z.size(), 1LL << 50, "s"); }).find("cannot expand") != std::string::npos);
  // every truncation fails (with the expected size known)
  for (size_t cut = 0; cut < z.size(); cut += 1 + cut / 16) {
    Bytes t(z.begin(), z.begin() + static_cast<long>(cut));
    BOOST_CHECK_MESSAGE(throwsLmError(t, static_cast<long long>(in.size())), "truncated at " << cut);
  }
  // random bit flips: either lm::Error or some output, never anything else (run under ASan/UBSan
  // to check memory safety)
  std::mt19937 g(5);
  int errors = 0;
  for (int k = 0; k < 2000; ++k) {
    Bytes c = z;
    int flips = 1 + int(g() % 4);
    for (int f = 0; f < flips; ++f) c[g() % c.size()] ^= uint8_t(1u << (g() % 8));
    try {
      lm::inflateRaw(c.data(), c.size(), -1, "flip");
    } catch (const lm::Error&) {
      ++errors;
    }
  }
  // and garbage
  for (int k = 0; k < 2000; ++k) {
    Bytes c = randomBytes(1 + g() % 400, g());
    try {
      lm::inflateRaw(c.data(), c.size(), k % 2 ? -1 : 64 * (long long)c.size(), "garbage");
    } catch (const lm::Error&) {
      ++errors;
    }
  }
  BOOST_TEST_MESSAGE("corrupt streams rejected: " << errors << " of 4000");
  BOOST_CHECK(errors > 2000);
}

BOOST_AUTO_TEST_SUITE_END()

BOOST_AUTO_TEST_SUITE(npy_parse)

BOOST_AUTO_TEST_CASE(dtypes_versions_and_order) {
  std::vector<float> f = {1.5f, -2.25f, 3.f, 4.f, 5.f, 6.f};
  for (int version : {1, 2, 3}) {
    Bytes b = npzw::npyOf("<f4", {2, 3}, f, false, version);
    lm::NpyArray a = lm::parseNpy(b.data(), b.size(), "f4");
    BOOST_CHECK_EQUAL(a.dtype, "<f4");
    BOOST_REQUIRE_EQUAL(a.shape.size(), 2u);
    BOOST_CHECK_EQUAL(a.shape[0], 2);
    BOOST_CHECK_EQUAL(a.shape[1], 3);
    BOOST_CHECK_EQUAL(a.size(), 6);
    for (int i = 0; i < 6; ++i) BOOST_CHECK_EQUAL(a.data[size_t(i)], double(f[size_t(i)]));
  }
  std::vector<double> d = {0.1, 1e300, -7.0};
  lm::NpyArray ad = lm::parseNpy(npzw::npyOf("<f8", {3}, d).data(), npzw::npyOf("<f8", {3}, d).size(), "f8");
  BOOST_CHECK(ad.data == d);
  std::vector<int32_t> i4 = {-1, 2, 2147483647};
  Bytes bi4 = npzw::npyOf("<i4", {3}, i4);
  BOOST_CHECK_EQUAL(lm::parseNpy(bi4.data(), bi4.size(), "i4").data[2], 2147483647.0);
  std::vector<int64_t> i8 = {-5, 1LL << 40};
  Bytes bi8 = npzw::npyOf("<i8", {1, 2}, i8);
  BOOST_CHECK_EQUAL(lm::parseNpy(bi8.data(), bi8.size(), "i8").data[1], double(1LL << 40));
  std::vector<uint32_t> u4 = {4000000000u};
  Bytes bu4 = npzw::npyOf("<u4", {1}, u4);
  BOOST_CHECK_EQUAL(lm::parseNpy(bu4.data(), bu4.size(), "u4").data[0], 4e9);
  std::vector<uint8_t> u1 = {0, 255, 7};
  Bytes bu1 = npzw::npyOf("|u1", {3}, u1);
  BOOST_CHECK_EQUAL(lm::parseNpy(bu1.data(), bu1.size(), "u1").data[1], 255.0);
  std::vector<uint8_t> b1 = {0, 1, 1, 0};
  Bytes bb1 = npzw::npyOf("|b1", {2, 2}, b1);
  lm::NpyArray ab = lm::parseNpy(bb1.data(), bb1.size(), "b1");
  BOOST_CHECK(ab.data == (std::vector<double>{0, 1, 1, 0}));
  // big-endian float32 / float64
  Bytes be4 = npzw::npy(">f4", {1}, "\x3f\xc0\x00\x00", 4);  // 1.5
  BOOST_CHECK_EQUAL(lm::parseNpy(be4.data(), be4.size(), ">f4").data[0], 1.5);
  Bytes be8 = npzw::npy(">f8", {1}, "\xc0\x1c\x00\x00\x00\x00\x00\x00", 8);  // -7
  BOOST_CHECK_EQUAL(lm::parseNpy(be8.data(), be8.size(), ">f8").data[0], -7.0);
  // scalar (shape ()) and empty arrays
  std::vector<double> one = {42.0};
  Bytes sc = npzw::npyOf("<f8", {}, one);
  lm::NpyArray as = lm::parseNpy(sc.data(), sc.size(), "scalar");
  BOOST_CHECK(as.shape.empty());
  BOOST_CHECK_EQUAL(as.size(), 1);
  BOOST_CHECK_EQUAL(as.data[0], 42.0);
  Bytes em = npzw::npy("<f4", {0, 3}, nullptr, 0);
  BOOST_CHECK_EQUAL(lm::parseNpy(em.data(), em.size(), "empty").size(), 0);
}

BOOST_AUTO_TEST_CASE(fortran_order_is_converted_to_c_order) {
  // a[i][j][k] = 100 i + 10 j + k with shape (2, 3, 4), stored column-major
  const int D0 = 2, D1 = 3, D2 = 4;
  std::vector<double> fort;
  for (int k = 0; k < D2; ++k)
    for (int j = 0; j < D1; ++j)
      for (int i = 0; i < D0; ++i) fort.push_back(100 * i + 10 * j + k);
  // column-major: first index fastest
  std::vector<double> colmajor(size_t(D0 * D1 * D2));
  for (int i = 0; i < D0; ++i)
    for (int j = 0; j < D1; ++j)
      for (int k = 0; k < D2; ++k) colmajor[size_t(i + D0 * (j + D1 * k))] = 100 * i + 10 * j + k;
  Bytes b = npzw::npyOf("<f8", {D0, D1, D2}, colmajor, true);
  lm::NpyArray a = lm::parseNpy(b.data(), b.size(), "fortran");
  for (int i = 0; i < D0; ++i)
    for (int j = 0; j < D1; ++j)
      for (int k = 0; k < D2; ++k) BOOST_CHECK_EQUAL(a.data[size_t((i * D1 + j) * D2 + k)], 100 * i + 10 * j + k);
  // 2-D float32 Fortran
  std::vector<float> m = {1, 4, 2, 5, 3, 6};  // [[1,2,3],[4,5,6]] column-major
  Bytes b2 = npzw::npyOf("<f4", {2, 3}, m, true);
  BOOST_CHECK(lm::parseNpy(b2.data(), b2.size(), "f2d").data == (std::vector<double>{1, 2, 3, 4, 5, 6}));
}

BOOST_AUTO_TEST_CASE(bad_headers) {
  std::vector<float> f = {1, 2, 3};
  Bytes good = npzw::npyOf("<f4", {3}, f);
  auto err = [](const Bytes& b) { return errorOf([&] { lm::parseNpy(b.data(), b.size(), "x.npy"); }); };
  Bytes badMagic = good;
  badMagic[1] = 'X';
  BOOST_CHECK(err(badMagic).find("x.npy: not a .npy array") == 0);
  Bytes badVersion = good;
  badVersion[6] = 9;
  BOOST_CHECK(err(badVersion).find("unsupported .npy version") != std::string::npos);
  Bytes truncHeader(good.begin(), good.begin() + 30);
  BOOST_CHECK(err(truncHeader).find("truncated .npy header") != std::string::npos);
  Bytes truncData(good.begin(), good.end() - 1);
  BOOST_CHECK(err(truncData).find("truncated .npy data") != std::string::npos);
  BOOST_CHECK(err(npzw::npyOf("<c8", {3}, f)).find("unsupported dtype '<c8'") != std::string::npos);
  BOOST_CHECK(err(npzw::npyOf("|O", {3}, f)).find("object arrays") != std::string::npos);
  // broken dict text
  Bytes broken = good;
  std::string hdr(broken.begin() + 10, broken.begin() + 64);
  size_t pos = hdr.find("'shape'");
  BOOST_REQUIRE(pos != std::string::npos);
  broken[10 + pos + 1] = 'X';  // 'Xhape'
  BOOST_CHECK(err(broken).find("bad .npy header") != std::string::npos);
  Bytes nonInt = npzw::npyOf("<f4", {3}, f);
  for (size_t i = 10; i + 1 < nonInt.size(); ++i)
    if (nonInt[i] == '(' ) { nonInt[i + 1] = '-'; break; }
  BOOST_CHECK(err(nonInt).find("bad .npy header") != std::string::npos);
  // huge shape must not allocate
  Bytes huge = npzw::npy("<f8", {1LL << 40, 1LL << 30}, nullptr, 0);
  BOOST_CHECK(!err(huge).empty());
  for (const Bytes& b : {badMagic, badVersion, truncHeader, truncData, broken})
    BOOST_CHECK(err(b).find('\n') == std::string::npos);
}

BOOST_AUTO_TEST_SUITE_END()

BOOST_AUTO_TEST_SUITE(npz_read)

namespace {
std::vector<npzw::Member> sampleMembers(int method) {
  std::vector<float> a(3 * 7);
  for (size_t i = 0; i < a.size(); ++i) a[i] = 0.25f * float(i) - 1.f;
  std::vector<double> b(5 * 4);
  for (size_t i = 0; i < b.size(); ++i) b[i] = std::sin(double(i));
  std::vector<int64_t> kin = {-1, 0, 0, 1, 2, 3};
  std::vector<uint8_t> pickle = {0x80, 0x02, '}', 'q', 0x00, '(', 'X', 0x06, 0, 0, 0, 'p', 'e', 'l', 'v', 'i', 's', 'K', 0, 'u', '.'};
  // a pickled object member: header says |O with shape (), then the pickle bytes
  Bytes obj = npzw::npy("|O", {}, pickle.data(), pickle.size());
  std::vector<npzw::Member> m;
  m.push_back({"a.npy", npzw::npyOf("<f4", {3, 7}, a), method});
  m.push_back({"joint2num.npy", obj, method});
  m.push_back({"b.npy", npzw::npyOf("<f8", {5, 4}, b, false, 2), method});
  m.push_back({"kintree.npy", npzw::npyOf("<i8", {2, 3}, kin), method});
  m.push_back({"notes.txt", Bytes{'h', 'i'}, method});
  return m;
}

void checkSample(const std::map<std::string, lm::NpyArray>& z) {
  BOOST_REQUIRE_EQUAL(z.size(), 3u);  // joint2num (pickled) and notes.txt skipped
  BOOST_REQUIRE(z.count("a") && z.count("b") && z.count("kintree"));
  BOOST_CHECK_EQUAL(z.at("a").shape[0], 3);
  BOOST_CHECK_EQUAL(z.at("a").shape[1], 7);
  BOOST_CHECK_EQUAL(z.at("a").data[20], 0.25 * 20 - 1);
  BOOST_CHECK_EQUAL(z.at("b").dtype, "<f8");
  BOOST_CHECK_EQUAL(z.at("b").data[7], std::sin(7.0));
  BOOST_CHECK_EQUAL(z.at("kintree").data[0], -1.0);
  BOOST_CHECK_EQUAL(z.at("kintree").data[5], 3.0);
}
}  // namespace

BOOST_AUTO_TEST_CASE(stored_deflate_and_zip64) {
  for (int method : {0, 8})
    for (npzw::Zip64 mode : {npzw::Zip64::kNone, npzw::Zip64::kNumpy, npzw::Zip64::kFull}) {
      BOOST_TEST_CONTEXT("method " << method << " zip64 mode " << int(mode)) {
        Bytes z = npzw::zip(sampleMembers(method), mode, mode == npzw::Zip64::kNone ? "a comment" : "");
        checkSample(lm::readNpzBytes(z, "mem.npz"));
      }
    }
  // mixed: stored + deflate members with different strategies in one archive, read from disk
  auto m = sampleMembers(8);
  m[0].method = 0;
  m[2].level = 1;
  m[2].strategy = Z_FIXED;
  m[3].strategy = Z_HUFFMAN_ONLY;
  std::string path = tmpPath("mixed.npz");
  npzw::writeFile(path, npzw::zip(m, npzw::Zip64::kNumpy));
  checkSample(lm::readNpz(path));
  std::remove(path.c_str());
}

BOOST_AUTO_TEST_CASE(fortran_member) {
  std::vector<float> m = {1, 4, 2, 5, 3, 6};
  Bytes z = npzw::zip({{"m.npy", npzw::npyOf("<f4", {2, 3}, m, true), 8}});
  auto r = lm::readNpzBytes(z, "f.npz");
  BOOST_CHECK(r.at("m").data == (std::vector<double>{1, 2, 3, 4, 5, 6}));
}

BOOST_AUTO_TEST_CASE(malformed_archives) {
  auto err = [](const Bytes& b) { return errorOf([&] { lm::readNpzBytes(b, "bad.npz"); }); };
  auto oneLine = [](const std::string& s) { return !s.empty() && s.find('\n') == std::string::npos; };
  // not a zip
  std::string txt = "this is not a zip file, just some text that is long enough";
  std::string e = err(Bytes(txt.begin(), txt.end()));
  BOOST_CHECK_MESSAGE(e.find("bad.npz: not a zip file") == 0, e);
  BOOST_CHECK(err(Bytes{}).find("not a zip file") != std::string::npos);
  // a bare .npy is not a zip
  std::vector<float> f = {1, 2, 3};
  BOOST_CHECK(err(npzw::npyOf("<f4", {3}, f)).find("not a zip file") != std::string::npos);

  for (int method : {0, 8}) {
    Bytes z = npzw::zip(sampleMembers(method), npzw::Zip64::kNumpy);
    // truncated at many lengths: always a clean lm::Error
    for (size_t cut = 0; cut < z.size(); cut += 1 + cut / 20) {
      Bytes t(z.begin(), z.begin() + static_cast<long>(cut));
      std::string et = err(t);
      BOOST_CHECK_MESSAGE(oneLine(et), "cut " << cut << ": '" << et << "'");
    }
    // random corruption: a clean lm::Error or a successful read, nothing else
    std::mt19937 g(uint32_t(method + 1));
    for (int k = 0; k < 500; ++k) {
      Bytes c = z;
      c[g() % c.size()] ^= uint8_t(1u << (g() % 8));
      try {
        lm::readNpzBytes(c, "flip.npz");
      } catch (const lm::Error& ex) {
        BOOST_CHECK(oneLine(ex.what()));
      }
    }
  }
  // CRC mismatch: flip one payload byte of a stored member (inside the float data of a.npy)
  {
    auto m = sampleMembers(0);
    Bytes z = npzw::zip(m);
    size_t at = 30 + m[0].name.size() + m[0].data.size() - 3;  // inside a.npy data
    z[at] ^= 0x40;
    std::string ec = err(z);
    BOOST_CHECK_MESSAGE(ec.find("bad.npz: a.npy: CRC-32 mismatch") == 0, ec);
  }
  // bad npy header inside the zip names the member
  {
    Bytes bad = npzw::npyOf("<f4", {3}, f);
    bad[0] = 'X';
    std::string eb = err(npzw::zip({{"v_template.npy", bad, 8}}));
    BOOST_CHECK_MESSAGE(eb.find("bad.npz: v_template.npy: not a .npy array") == 0, eb);
    Bytes badDtype = npzw::npyOf("<c8", {3}, f);
    std::string ed = err(npzw::zip({{"f.npy", badDtype, 0}}));
    BOOST_CHECK_MESSAGE(ed.find("bad.npz: f.npy: unsupported dtype") == 0, ed);
  }
  // unsupported compression method
  {
    Bytes z = npzw::zip({{"a.npy", npzw::npyOf("<f4", {3}, f), 0}});
    z[8] = 12;  // local header method (bzip2) — the central directory is what counts:
    size_t cd = 0;
    for (size_t i = 0; i + 4 <= z.size(); ++i)
      if (z[i] == 0x50 && z[i + 1] == 0x4b && z[i + 2] == 1 && z[i + 3] == 2) { cd = i; break; }
    z[cd + 10] = 12;
    BOOST_CHECK(err(z).find("unsupported zip compression method 12") != std::string::npos);
  }
  // a deflate member whose central directory claims a huge uncompressed size (ZIP64 extra)
  {
    Bytes z = npzw::zip({{"a.npy", npzw::npyOf("<f4", {3}, f), 8}}, npzw::Zip64::kFull);
    size_t cd = 0;
    for (size_t i = 0; i + 4 <= z.size(); ++i)
      if (z[i] == 0x50 && z[i + 1] == 0x4b && z[i + 2] == 1 && z[i + 3] == 2) { cd = i; break; }
    size_t extra = cd + 46 + 5 + 4;  // ZIP64 extra data: usize first
    for (int b = 0; b < 8; ++b) z[extra + size_t(b)] = b == 5 ? 0x10 : 0;  // 2^44 bytes
    std::string eh = err(z);
    BOOST_CHECK_MESSAGE(eh.find("bad.npz: a.npy: ") == 0 && oneLine(eh), eh);
  }
  // missing file
  std::string em = errorOf([] { lm::readNpz(tmpPath("does_not_exist.npz")); });
  BOOST_CHECK(em.find("does_not_exist.npz: cannot open file") != std::string::npos);
}

BOOST_AUTO_TEST_SUITE_END()
