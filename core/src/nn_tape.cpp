// longmotion nn — Tape: leaves, custom ops, the reverse pass.
#include "nn_internal.h"

namespace lm::nn {

using detail::Node;

const Tensor& Var::value() const {
  if (!valid()) throw Error("Var::value: none");
  return tape->val(id);
}
const Shape& Var::shape() const { return value().shape; }
const Tensor& Var::grad() const {
  if (!valid()) throw Error("Var::grad: none");
  return tape->grad(*this);
}

Tape::Tape() = default;
Tape::~Tape() = default;

int Tape::newNode(int op, const Shape& shape, bool requiresGrad) {
  if (count_ == int(nodes_.size())) nodes_.push_back(std::make_unique<Node>());
  Node& n = *nodes_[count_];
  n.op = op;
  n.value.resize(shape);
  n.param = nullptr;
  n.ref = nullptr;
  n.inputs.clear();
  n.custom.reset();
  n.requiresGrad = requiresGrad;
  n.reached = false;
  return count_++;
}

void Tape::clear() {
  for (int i = 0; i < count_; ++i) {
    nodes_[i]->custom.reset();
    nodes_[i]->param = nullptr;
    nodes_[i]->ref = nullptr;
  }
  count_ = 0;
}

void Tape::check(Var v, const char* what) const {
  if (!v.valid()) throw Error(std::string(what) + ": input is none");
  if (v.tape != this) throw Error(std::string(what) + ": input is from another tape");
  if (v.id >= count_) throw Error(std::string(what) + ": stale input (tape was cleared)");
}

const Tensor& Tape::val(int id) const {
  const Node& n = *nodes_[id];
  return n.param ? n.param->value : n.ref ? *n.ref : n.value;
}

Tensor& Tape::gradAcc(int id) {
  Node& n = *nodes_[id];
  if (n.param) return n.param->grad;
  if (!n.reached) {
    n.grad.resize(n.value.shape);
    n.grad.data.setZero();
    n.reached = true;
  }
  return n.grad;
}

Tensor& Tape::gradOut(int id, bool& assign) {
  Node& n = *nodes_[id];
  assign = false;
  if (n.param) return n.param->grad;
  if (!n.reached) {
    n.grad.resize(n.value.shape);
    n.reached = true;
    assign = true;
  }
  return n.grad;
}

Var Tape::constant(const Tensor& t) {
  int id = newNode(detail::kLeaf, t.shape, false);
  nodes_[id]->value.data = t.data;
  return Var{this, id};
}

Var Tape::constantRef(const Tensor& t) {
  int id = newNode(detail::kLeaf, Shape{}, false);
  nodes_[id]->ref = &t;
  return Var{this, id};
}

Var Tape::input(const Tensor& t, bool requiresGrad) {
  int id = newNode(detail::kLeaf, t.shape, requiresGrad);
  nodes_[id]->value.data = t.data;
  return Var{this, id};
}

Var Tape::param(Parameter& p) {
  int id = newNode(detail::kParam, Shape{}, true);
  Node& n = *nodes_[id];
  n.param = &p;
  if (p.grad.shape != p.value.shape) p.grad = Tensor::zeros(p.value.shape);
  return Var{this, id};
}

Var Tape::custom(std::shared_ptr<CustomOp> op, const std::vector<Var>& inputs) {
  if (!op) throw Error("Tape::custom: op is null");
  std::string what = "custom op '" + op->name() + "'";
  bool rg = false;
  for (const Var& v : inputs) {
    check(v, what.c_str());
    rg = rg || needsGrad(v.id);
  }
  std::vector<const Tensor*> in;
  for (const Var& v : inputs) in.push_back(&val(v.id));
  int id = newNode(detail::kCustom, Shape{}, rg);
  Node& n = *nodes_[id];
  for (const Var& v : inputs) n.inputs.push_back(v.id);
  op->forward(in, n.value);
  if (n.value.data.rows() != n.value.shape.rows() || n.value.data.cols() != n.value.shape.cols())
    throw Error(what + ": forward left the output inconsistent with its shape " + n.value.shape.str() +
                " (use out.resize(shape))");
  n.custom = std::move(op);
  return Var{this, id};
}

const Tensor& Tape::value(Var v) const {
  check(v, "Tape::value");
  return val(v.id);
}

const Tensor& Tape::grad(Var v) const {
  check(v, "Tape::grad");
  const Node& n = *nodes_[v.id];
  if (n.param) return n.param->grad;
  if (n.reached) return n.grad;
  zeroGrad_ = Tensor::zeros(n.value.shape);
  return zeroGrad_;
}

void Tape::backward(Var loss) {
  check(loss, "Tape::backward");
  if (val(loss.id).numel() != 1)
    throw Error("Tape::backward: loss must have one element, got shape " + val(loss.id).shape.str() +
                " (use backward(out, seed))");
  Tensor seed(val(loss.id).shape);
  seed.data.setOnes();
  backward(loss, seed);
}

bool Tape::beginBackward(Var out, const Tensor& seed) {
  check(out, "Tape::backward");
  if (seed.shape != val(out.id).shape)
    throw Error("Tape::backward: seed shape " + seed.shape.str() + " != output shape " + val(out.id).shape.str());
  for (int i = 0; i < count_; ++i) nodes_[i]->reached = false;
  return needsGrad(out.id);
}

void Tape::backward(Var out, const Tensor& seed) {
  if (!beginBackward(out, seed)) return;
  gradAcc(out.id).data += seed.data;
  reverse(out.id);
}

void Tape::backwardSwap(Var out, Tensor& seed) {
  if (!beginBackward(out, seed)) return;
  Node& o = *nodes_[out.id];
  if (o.param) {  // a parameter's grad accumulates: no swap
    o.param->grad.data += seed.data;
  } else {
    std::swap(o.grad, seed);
    o.reached = true;
    if (seed.shape != o.grad.shape) seed.resize(o.grad.shape);
  }
  reverse(out.id);
}

void Tape::reverse(int outId) {
  for (int id = outId; id >= 0; --id) {
    Node& n = *nodes_[id];
    if (!n.reached || !n.requiresGrad || n.op == detail::kLeaf || n.op == detail::kParam) continue;
    if (n.op == detail::kCustom) {
      std::vector<const Tensor*> in;
      std::vector<Tensor*> din;
      for (int j : n.inputs) {
        in.push_back(&val(j));
        din.push_back(needsGrad(j) ? &gradAcc(j) : nullptr);
      }
      n.custom->backward(in, n.value, n.grad, din);
      continue;
    }
    if (detail::backwardBasic(*this, id)) continue;
    if (detail::backwardSpecial(*this, id)) continue;
    throw Error("Tape::backward: internal: no backward for op " + std::to_string(n.op));
  }
}

namespace detail {
Tape& tapeOf(const char* what, std::initializer_list<Var> vs) {
  Tape* t = nullptr;
  for (const Var& v : vs) {
    if (!v.valid()) throw Error(std::string(what) + ": input is none");
    if (!t) t = v.tape;
    t->check(v, what);
  }
  if (!t) throw Error(std::string(what) + ": no inputs");
  return *t;
}
}  // namespace detail

}  // namespace lm::nn
