// longmotion — NumPy .npy / .npz reading and raw DEFLATE decoding.
//
// Own inflate (RFC 1951) instead of zlib because the WebAssembly build has no zlib
// (Debian's emscripten cache is frozen and offline); the native tests cross-check it with zlib.
#pragma once
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "longmotion/common.h"

namespace lm {

/// Decodes a raw DEFLATE stream (no zlib header). expectedSize, if ≥ 0, is checked.
/// Throws lm::Error("<what>: ...") on corrupt data.
std::vector<uint8_t> inflateRaw(const uint8_t* data, size_t size, long long expectedSize,
                                const std::string& what);

/// One numeric array, converted to double, in C (row-major) order whatever the file's order.
struct NpyArray {
  std::vector<int64_t> shape;
  std::vector<double> data;
  std::string dtype;   ///< descr as in the file, e.g. "<f4"
  int64_t size() const;
};

/// Parses one .npy byte buffer. Throws lm::Error("<what>: reason") for bad magic, header,
/// unsupported dtype (object arrays included: see readNpz) or truncated data.
NpyArray parseNpy(const uint8_t* data, size_t size, const std::string& what);

/// Reads an .npz (zip: stored or deflate members, ZIP64, central directory). Members whose
/// dtype is object (pickled, '|O') are skipped; keys drop the ".npy" suffix.
std::map<std::string, NpyArray> readNpz(const std::string& path);
std::map<std::string, NpyArray> readNpzBytes(const std::vector<uint8_t>& bytes, const std::string& what);

}  // namespace lm
