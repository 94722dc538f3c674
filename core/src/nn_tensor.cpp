// longmotion nn — Shape, Tensor, Rng.
#include <cmath>
#include <ostream>
#include <sstream>

#include "longmotion/nn/tensor.h"
#include "longmotion/portable_math.h"

namespace lm::nn {

Shape::Shape(std::initializer_list<int> dims) {
  if (dims.size() > size_t(kMaxRank))
    throw Error("Shape: rank " + std::to_string(dims.size()) + " exceeds " + std::to_string(kMaxRank));
  for (int v : dims) {
    if (v < 0) throw Error("Shape: negative dimension " + std::to_string(v));
    d[rank++] = v;
  }
}

Shape Shape::fromVector(const std::vector<int64_t>& dims) {
  if (dims.size() > size_t(kMaxRank))
    throw Error("Shape: rank " + std::to_string(dims.size()) + " exceeds " + std::to_string(kMaxRank));
  Shape s;
  for (int64_t v : dims) {
    if (v < 0 || v > int64_t(0x7fffffff)) throw Error("Shape: dimension " + std::to_string(v) + " out of range");
    s.d[s.rank++] = int(v);
  }
  return s;
}

int Shape::axis(int a, const char* what) const {
  int r = a < 0 ? a + rank : a;
  if (r < 0 || r >= rank)
    throw Error(std::string(what) + ": axis " + std::to_string(a) + " out of range for shape " + str());
  return r;
}

int Shape::dim(int a) const { return d[axis(a, "Shape::dim")]; }

int64_t Shape::numel() const {
  int64_t n = 1;
  for (int i = 0; i < rank; ++i) n *= d[i];
  return n;
}

int Shape::rows() const {
  int64_t n = 1;
  for (int i = 0; i + 1 < rank; ++i) n *= d[i];
  return int(n);
}

bool Shape::operator==(const Shape& o) const {
  if (rank != o.rank) return false;
  for (int i = 0; i < rank; ++i)
    if (d[i] != o.d[i]) return false;
  return true;
}

std::string Shape::str() const {
  std::ostringstream s;
  s << '[';
  for (int i = 0; i < rank; ++i) s << (i ? ", " : "") << d[i];
  s << ']';
  return s.str();
}

std::ostream& operator<<(std::ostream& os, const Shape& s) { return os << s.str(); }

void Tensor::resize(const Shape& s) {
  shape = s;
  data.resize(s.rows(), s.cols());
}

Tensor Tensor::zeros(const Shape& s) {
  Tensor t(s);
  t.data.setZero();
  return t;
}

Tensor Tensor::full(const Shape& s, float v) {
  Tensor t(s);
  t.data.setConstant(v);
  return t;
}

Tensor Tensor::from(const Shape& s, const std::vector<float>& values) {
  if (int64_t(values.size()) != s.numel())
    throw Error("Tensor::from: " + std::to_string(values.size()) + " values for shape " + s.str());
  Tensor t(s);
  std::copy(values.begin(), values.end(), t.data.data());
  return t;
}

Tensor Tensor::fromMat(const Mat& m) {
  Tensor t(Shape{int(m.rows()), int(m.cols())});
  t.data = m;
  return t;
}

Tensor Tensor::scalar(float v) {
  Tensor t(Shape{});
  t.data(0, 0) = v;
  return t;
}

float Tensor::item() const {
  if (numel() != 1) throw Error("Tensor::item: tensor of shape " + shape.str() + " has more than one element");
  return data(0, 0);
}

// ---------------------------------------------------------------- Rng
static uint64_t splitmix64(uint64_t& x) {
  uint64_t z = (x += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

Rng::Rng(uint64_t seed) {
  uint64_t x = seed;
  s_[0] = splitmix64(x);
  s_[1] = splitmix64(x);
  if (s_[0] == 0 && s_[1] == 0) s_[1] = 1;
}

uint64_t Rng::next() {  // xoroshiro128+
  uint64_t s0 = s_[0], s1 = s_[1];
  uint64_t r = s0 + s1;
  s1 ^= s0;
  s_[0] = ((s0 << 24) | (s0 >> 40)) ^ s1 ^ (s1 << 16);
  s_[1] = (s1 << 37) | (s1 >> 27);
  return r;
}

float Rng::uniform() { return float(next() >> 40) * (1.0f / 16777216.0f); }

float Rng::uniform(float lo, float hi) { return lo + (hi - lo) * uniform(); }

float Rng::normal() {
  if (haveSpare_) {
    haveSpare_ = false;
    return spare_;
  }
  // Box-Muller in double for accuracy; u1 in (0, 1].
  double u1 = (double(next() >> 11) + 1.0) * (1.0 / 9007199254740992.0);
  double u2 = double(next() >> 11) * (1.0 / 9007199254740992.0);
  double r = std::sqrt(-2.0 * pm::log(u1)), th = 6.283185307179586 * u2;
  spare_ = float(r * pm::sin(th));
  haveSpare_ = true;
  return float(r * pm::cos(th));
}

void Rng::fillUniform(Tensor& t, float lo, float hi) {
  float* p = t.ptr();
  for (int64_t i = 0, n = t.numel(); i < n; ++i) p[i] = uniform(lo, hi);
}

void Rng::fillNormal(Tensor& t, float mean, float stddev) {
  float* p = t.ptr();
  for (int64_t i = 0, n = t.numel(); i < n; ++i) p[i] = mean + stddev * normal();
}

}  // namespace lm::nn
