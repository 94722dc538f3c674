// longmotion — minimal PNG writer (8-bit RGB, zlib stream of stored deflate blocks; no zlib
// dependency, so it works in the WebAssembly build too).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace lm {

struct RgbImage {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;  ///< width × height × 3, row-major, top row first
  RgbImage() = default;
  RgbImage(int w, int h, std::uint8_t r = 0, std::uint8_t g = 0, std::uint8_t b = 0);
  void set(int x, int y, std::uint8_t r, std::uint8_t g, std::uint8_t b) {
    if (x < 0 || y < 0 || x >= width || y >= height) return;
    std::uint8_t* p = &rgb[(size_t(y) * size_t(width) + size_t(x)) * 3];
    p[0] = r; p[1] = g; p[2] = b;
  }
};

/// PNG file bytes for the image. Throws lm::Error for an empty or inconsistent image.
std::string encodePng(const RgbImage& image);
/// encodePng + atomic write (temporary + rename). Throws lm::Error naming the path.
void writePng(const std::string& path, const RgbImage& image);

}  // namespace lm
