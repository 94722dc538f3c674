// Test helper: finite-difference gradient check for tape ops and layers.
//
// Every checked quantity is a Parameter (inputs of op tests are wrapped in Parameters too), so
// one mechanism covers ops and layers. The scalar probed is L = Σ w ⊙ y with fixed random
// weights w (so every output element matters), evaluated in double from the float forward.
// Central differences with step h; per element |fd − analytic| ≤ atol + rtol·max(|fd|, |an|).
#pragma once
#include <boost/test/unit_test.hpp>
#include <cmath>
#include <functional>
#include <sstream>

#include "longmotion/nn/ops.h"

namespace gc {

using namespace lm::nn;

struct Tol {
  float h = 1e-3f;
  double atol = 1e-3;
  double rtol = 1e-2;
};

inline double probe(const Tensor& y, const Tensor& w) {
  double s = 0;
  for (int64_t i = 0; i < y.numel(); ++i) s += double(y.ptr()[i]) * double(w.ptr()[i]);
  return s;
}

/// Returns the worst |fd − an| / (atol + rtol·scale) ratio (≤ 1 passes) and reports failures.
inline double check(const std::string& what, const std::vector<Parameter*>& params,
                    const std::function<Var(Tape&)>& build, Tol tol = Tol(), uint64_t seed = 7,
                    bool report = true) {
  Tape tape;
  Var y = build(tape);
  Tensor w(y.shape());
  Rng rng(seed);
  rng.fillNormal(w);
  for (Parameter* p : params) p->grad = Tensor::zeros(p->value.shape);
  tape.backward(y, w);
  double worst = 0;
  int failures = 0;
  for (Parameter* p : params) {
    Tensor an = p->grad;
    for (int64_t i = 0; i < p->value.numel(); ++i) {
      float& v = p->value.ptr()[i];
      const float v0 = v;
      float h = tol.h * std::max(1.f, std::abs(v0));
      Tape t1, t2;
      v = v0 + h;
      double lp = probe(build(t1).value(), w);
      v = v0 - h;
      double lm = probe(build(t2).value(), w);
      v = v0;
      double fd = (lp - lm) / (double(v0 + h) - double(v0 - h));
      double a = an.ptr()[i];
      double ratio = std::abs(fd - a) / (tol.atol + tol.rtol * std::max(std::abs(fd), std::abs(a)));
      worst = std::max(worst, ratio);
      if (report && ratio > 1 && failures++ < 5) {
        std::ostringstream o;
        o << what << ": " << p->name << "[" << i << "] analytic " << a << " vs finite difference " << fd;
        BOOST_ERROR(o.str());
      }
    }
  }
  BOOST_TEST_MESSAGE(what << ": worst error ratio " << worst);
  return worst;
}

/// A parameter filled with uniform values in [lo, hi), optionally pushed away from 0 by `gap`.
inline Parameter& rnd(ParamStore& ps, const std::string& name, const Shape& s, Rng& rng, float lo = -1.f,
                      float hi = 1.f, float gap = 0.f) {
  Parameter& p = ps.add(name, s);
  rng.fillUniform(p.value, lo, hi);
  if (gap > 0)
    for (int64_t i = 0; i < p.value.numel(); ++i) {
      float& v = p.value.ptr()[i];
      if (std::abs(v) < gap) v = v < 0 ? v - gap : v + gap;
    }
  return p;
}

}  // namespace gc
