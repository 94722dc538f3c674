// PNG writer: IHDR + one IDAT holding a zlib stream of stored (uncompressed) deflate blocks + IEND.
#include "longmotion/png_write.h"
#include "longmotion/atomic_write.h"

#include <cstdio>
#include <fstream>

#include "longmotion/common.h"

namespace lm {

namespace {
uint32_t crc32(const unsigned char* p, size_t n, uint32_t c = 0xffffffffu) {
  static uint32_t table[256];
  static bool init = false;
  if (!init) {
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t x = i;
      for (int k = 0; k < 8; ++k) x = (x & 1) ? 0xedb88320u ^ (x >> 1) : x >> 1;
      table[i] = x;
    }
    init = true;
  }
  for (size_t i = 0; i < n; ++i) c = table[(c ^ p[i]) & 0xff] ^ (c >> 8);
  return c;
}
void be32(std::string& s, uint32_t v) {
  s.push_back(char(v >> 24)); s.push_back(char(v >> 16)); s.push_back(char(v >> 8)); s.push_back(char(v));
}
void chunk(std::string& out, const char* type, const std::string& data) {
  be32(out, uint32_t(data.size()));
  std::string td = std::string(type, 4) + data;
  out += td;
  be32(out, crc32(reinterpret_cast<const unsigned char*>(td.data()), td.size()) ^ 0xffffffffu);
}
}  // namespace

RgbImage::RgbImage(int w, int h, std::uint8_t r, std::uint8_t g, std::uint8_t b) : width(w), height(h) {
  rgb.resize(size_t(w) * size_t(h) * 3);
  for (size_t i = 0; i < rgb.size(); i += 3) { rgb[i] = r; rgb[i + 1] = g; rgb[i + 2] = b; }
}

std::string encodePng(const RgbImage& im) {
  if (im.width <= 0 || im.height <= 0 || im.rgb.size() != size_t(im.width) * size_t(im.height) * 3)
    throw Error("png: image is empty or its pixel buffer has the wrong size");
  // Raw scanlines with filter byte 0.
  std::string raw;
  raw.reserve(size_t(im.height) * (size_t(im.width) * 3 + 1));
  for (int y = 0; y < im.height; ++y) {
    raw.push_back(0);
    raw.append(reinterpret_cast<const char*>(&im.rgb[size_t(y) * size_t(im.width) * 3]), size_t(im.width) * 3);
  }
  std::string z;
  z.push_back(0x78);
  z.push_back(0x01);
  size_t pos = 0;
  do {
    const size_t len = std::min<size_t>(65535, raw.size() - pos);
    const bool last = pos + len == raw.size();
    z.push_back(last ? 1 : 0);
    z.push_back(char(len & 0xff)); z.push_back(char(len >> 8));
    z.push_back(char(~len & 0xff)); z.push_back(char((~len >> 8) & 0xff));
    z.append(raw, pos, len);
    pos += len;
  } while (pos < raw.size());
  uint32_t a = 1, b = 0;
  for (unsigned char c : raw) { a = (a + c) % 65521u; b = (b + a) % 65521u; }
  be32(z, (b << 16) | a);
  std::string out("\x89PNG\r\n\x1a\n", 8);
  std::string ihdr;
  be32(ihdr, uint32_t(im.width));
  be32(ihdr, uint32_t(im.height));
  ihdr += std::string("\x08\x02\x00\x00\x00", 5);  // 8-bit, RGB, deflate, no filter method, no interlace
  chunk(out, "IHDR", ihdr);
  chunk(out, "IDAT", z);
  chunk(out, "IEND", "");
  return out;
}

void writePng(const std::string& path, const RgbImage& im) { writeFileAtomically(path, encodePng(im)); }

}  // namespace lm
