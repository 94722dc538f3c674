// longmotion nn — ParamStore.
#include "longmotion/nn/params.h"

namespace lm::nn {

Parameter& ParamStore::add(const std::string& name, const Shape& shape) {
  if (name.empty()) throw Error("ParamStore::add: empty parameter name");
  if (byName_.count(name)) throw Error("ParamStore::add: parameter '" + name + "' already exists");
  storage_.emplace_back();
  Parameter& p = storage_.back();
  p.name = name;
  p.value = Tensor::zeros(shape);
  p.grad = Tensor::zeros(shape);
  order_.push_back(&p);
  byName_[name] = &p;
  return p;
}

Parameter* ParamStore::find(const std::string& name) {
  auto it = byName_.find(name);
  return it == byName_.end() ? nullptr : it->second;
}

const Parameter* ParamStore::find(const std::string& name) const {
  auto it = byName_.find(name);
  return it == byName_.end() ? nullptr : it->second;
}

Parameter& ParamStore::get(const std::string& name) {
  Parameter* p = find(name);
  if (!p) throw Error("parameter '" + name + "' not found");
  return *p;
}

std::vector<Parameter*> ParamStore::withPrefix(const std::string& prefix) const {
  std::vector<Parameter*> out;
  for (Parameter* p : order_)
    if (p->name.compare(0, prefix.size(), prefix) == 0) out.push_back(p);
  return out;
}

void ParamStore::zeroGrad() {
  for (Parameter* p : order_) {
    if (p->grad.shape != p->value.shape) p->grad.resize(p->value.shape);
    p->grad.data.setZero();
  }
}

int64_t ParamStore::numel() const {
  int64_t n = 0;
  for (const Parameter* p : order_) n += p->value.numel();
  return n;
}

}  // namespace lm::nn
