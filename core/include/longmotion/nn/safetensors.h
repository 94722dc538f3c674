// longmotion nn — safetensors files (https://github.com/huggingface/safetensors format):
//   8 bytes: little-endian u64 N = header length
//   N bytes: UTF-8 JSON {"<name>": {"dtype": "F32"|"F16", "shape": [..], "data_offsets": [begin, end]},
//                        ..., "__metadata__": {"key": "value"}}   (may be padded with spaces)
//   data:    little-endian tensor bytes; offsets are relative to the start of this section.
// We read and write F32 and F16 (F16 is converted to float32 on load; on save, round to nearest
// even, overflow → ±inf). Everything else is rejected with a clear lm::Error naming the source,
// the tensor and the reason. Works from memory (WebAssembly without a file system) or files.
#pragma once
#include <map>
#include <string>
#include <vector>

#include "longmotion/nn/params.h"

namespace lm::nn {

/// Storage of float tensors. Q8: weight matrices (rank ≥ 2, ≥ 1024 elements) as int8 with one
/// float32 scale per row of the first dimension (stored as tensor "<name>.q8_scale", the row's
/// max |x| / 127; a row's error ≤ half a step), everything else float16. Decoding dequantizes
/// (value = q · scale, the same float on every target) and hides the scale tensors.
enum class Dtype { F32, F16, Q8 };

/// Largest safetensors file read by loadSafetensors / loadParams (bytes).
constexpr std::size_t kMaxSafetensorsBytes = std::size_t(1) << 30;

struct NamedTensor {
  std::string name;
  const Tensor* tensor;
};

/// Serializes tensors (names unique and non-empty, not "__metadata__") to safetensors bytes.
/// Tensors are laid out in the given order; the header is padded to a multiple of 8 bytes.
std::string encodeSafetensors(const std::vector<NamedTensor>& tensors, Dtype dtype = Dtype::F32,
                              const std::map<std::string, std::string>& metadata = {});

/// Parses safetensors bytes. `source` names the input in error messages (a path or "buffer").
/// Validates: header length within the file, JSON object, every entry has a supported dtype, a
/// shape of non-negative ints (rank ≤ kMaxRank), data_offsets [begin ≤ end] inside the data
/// section with end − begin = numel × dtype size, no overlapping ranges. metadata, if given,
/// receives "__metadata__" (string values only).
std::map<std::string, Tensor> decodeSafetensors(const std::string& bytes, const std::string& source = "buffer",
                                                std::map<std::string, std::string>* metadata = nullptr);

/// File versions (read whole file / write atomically via a temporary + rename). Errors name the path.
void saveSafetensors(const std::string& path, const std::vector<NamedTensor>& tensors, Dtype dtype = Dtype::F32,
                     const std::map<std::string, std::string>& metadata = {});
std::map<std::string, Tensor> loadSafetensors(const std::string& path,
                                              std::map<std::string, std::string>* metadata = nullptr);

/// All parameters of a store by name, in creation order.
std::string encodeParams(const ParamStore& ps, Dtype dtype = Dtype::F32,
                         const std::map<std::string, std::string>& metadata = {});
void saveParams(const ParamStore& ps, const std::string& path, Dtype dtype = Dtype::F32,
                const std::map<std::string, std::string>& metadata = {});

/// Loads parameter values by name. Throws lm::Error "<source>: ..." when a parameter of the store
/// is missing from the file ("missing tensor 'x'"), has another shape ("tensor 'x' has shape [..],
/// parameter expects [..]"), or — unless allowExtra — the file holds a tensor the store lacks.
/// Parameters holding NaN or infinity are refused too ("tensor 'x' holds NaN or infinite values").
/// On error nothing is modified. Gradients are left untouched. With a prefix, parameter x is read
/// from tensor prefix + x, and only tensors that start with the prefix count as extra (several
/// stores in one file, e.g. the members of an ensemble: "m0/…", "m1/…").
void decodeParams(ParamStore& ps, const std::string& bytes, const std::string& source = "buffer",
                  bool allowExtra = false, const std::string& prefix = "");
/// The same from tensors already decoded (decodeSafetensors): one decode for several stores of a file.
void assignParams(ParamStore& ps, const std::map<std::string, Tensor>& tensors, const std::string& source = "buffer",
                  bool allowExtra = false, const std::string& prefix = "");
void loadParams(ParamStore& ps, const std::string& path, bool allowExtra = false);

/// IEEE half ↔ float conversions used by the F16 path (exposed for tests).
uint16_t floatToHalf(float f);
float halfToFloat(uint16_t h);

}  // namespace lm::nn
