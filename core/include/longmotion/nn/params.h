// longmotion nn — named trainable parameters.
//
// A Parameter owns a value and its accumulated gradient (same shape). A ParamStore owns the
// parameters of one model under unique dotted names ("encoder.fc1.weight", PyTorch style) in
// creation order; layers keep pointers into it (stable for the store's lifetime). Gradients
// ACCUMULATE across backward passes until zeroGrad(), as in PyTorch.
#pragma once
#include <deque>
#include <map>
#include <string>
#include <vector>

#include "longmotion/nn/tensor.h"

namespace lm::nn {

struct Parameter {
  std::string name;
  Tensor value;
  Tensor grad;  ///< same shape as value; zero after creation / zeroGrad()
  bool trainable = true;  ///< false: the optimizer skips it (frozen), backward still fills grad
};

class ParamStore {
 public:
  ParamStore() = default;
  ParamStore(const ParamStore&) = delete;             // layers hold pointers into the store
  ParamStore& operator=(const ParamStore&) = delete;

  /// Creates a zero parameter. Throws lm::Error if the name is empty or already used.
  Parameter& add(const std::string& name, const Shape& shape);
  /// nullptr when absent.
  Parameter* find(const std::string& name);
  const Parameter* find(const std::string& name) const;
  /// Throws lm::Error "parameter 'name' not found" when absent.
  Parameter& get(const std::string& name);
  /// All parameters in creation order.
  const std::vector<Parameter*>& all() const { return order_; }
  /// Parameters whose name starts with prefix (e.g. "posenet.").
  std::vector<Parameter*> withPrefix(const std::string& prefix) const;
  void zeroGrad();
  int64_t numel() const;  ///< total scalar count
  size_t size() const { return order_.size(); }

 private:
  std::deque<Parameter> storage_;
  std::vector<Parameter*> order_;
  std::map<std::string, Parameter*> byName_;
};

}  // namespace lm::nn
