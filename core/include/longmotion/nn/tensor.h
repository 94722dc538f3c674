// longmotion nn — float32 tensors and the explicit random number generator.
//
// A Tensor is a dense float32 array of rank 0..6 stored row-major and contiguous. Its storage is
// an Eigen row-major matrix `data` of rows() × cols(), where cols() is the LAST dimension and
// rows() the product of all others: batch × features is [B, F] → B×F; batch × points × features
// [B, N, F] → (B·N)×F; batch × time × features [B, T, F] → (B·T)×F. A scalar is rank 0 (1×1).
// So a Linear over points is one matmul over (B·N) rows, and raw `data.data()` walks the tensor
// in ordinary row-major (C) order.
#pragma once
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <initializer_list>
#include <iosfwd>
#include <string>
#include <vector>

#include "longmotion/common.h"

namespace lm::nn {

/// Row-major float matrix: the storage type of every tensor.
using Mat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

constexpr int kMaxRank = 6;

/// Tensor shape: rank 0..kMaxRank, every dimension ≥ 0.
struct Shape {
  std::array<int, kMaxRank> d{};
  int rank = 0;

  Shape() = default;
  /// Throws lm::Error if more than kMaxRank dimensions or a negative one.
  Shape(std::initializer_list<int> dims);
  static Shape fromVector(const std::vector<int64_t>& dims);  ///< same checks; also dims < 2^31
  int operator[](int i) const { return d[i]; }
  int& operator[](int i) { return d[i]; }
  /// Dimension with Python-style negative index (-1 = last). Throws on out-of-range axis.
  int dim(int axis) const;
  /// Normalizes a (possibly negative) axis to 0..rank-1; throws "<what>: axis A out of range for shape S".
  int axis(int a, const char* what) const;
  int64_t numel() const;
  /// Storage rows (product of all but the last dim; 1 for rank 0) and cols (last dim; 1 for rank 0).
  int rows() const;
  int cols() const { return rank == 0 ? 1 : d[rank - 1]; }
  bool operator==(const Shape& o) const;
  bool operator!=(const Shape& o) const { return !(*this == o); }
  std::string str() const;  ///< "[16, 2048, 3]"
};
std::ostream& operator<<(std::ostream& os, const Shape& s);  ///< writes s.str()

/// Dense float32 tensor (value semantics; copying copies the data).
struct Tensor {
  Shape shape;
  Mat data;  ///< shape.rows() × shape.cols()

  Tensor() : data(1, 1) { data(0, 0) = 0; }
  explicit Tensor(const Shape& s) { resize(s); }
  /// Resizes to s (no reallocation if numel is unchanged); contents unspecified.
  void resize(const Shape& s);
  static Tensor zeros(const Shape& s);
  static Tensor full(const Shape& s, float v);
  /// Copies values (row-major order); throws if values.size() != numel.
  static Tensor from(const Shape& s, const std::vector<float>& values);
  /// Matrix → 2-D tensor [rows, cols].
  static Tensor fromMat(const Mat& m);
  static Tensor scalar(float v);
  int64_t numel() const { return shape.numel(); }
  float* ptr() { return data.data(); }
  const float* ptr() const { return data.data(); }
  float item() const;  ///< the only value of a 1-element tensor; throws otherwise
};

/// Small deterministic RNG (xoroshiro128+, seeded through splitmix64). The same seed
/// gives the same numbers on every platform and compiler (unlike std::normal_distribution), so
/// native and WebAssembly builds sample identically. Not thread-safe: one per computation.
class Rng {
 public:
  explicit Rng(uint64_t seed = 0x9E3779B97F4A7C15ull);
  uint64_t next();                 ///< 64 random bits
  float uniform();                 ///< [0, 1)
  float uniform(float lo, float hi);
  float normal();                  ///< N(0, 1), Box-Muller
  void fillUniform(Tensor& t, float lo, float hi);
  void fillNormal(Tensor& t, float mean = 0.f, float stddev = 1.f);

 private:
  uint64_t s_[2];
  bool haveSpare_ = false;
  float spare_ = 0.f;
};

}  // namespace lm::nn
