// longmotion nn — the tape: a recorded computation and its reverse-mode gradient.
//
// Build a graph by creating leaves on a Tape (constant / input / param) and applying the
// operations of longmotion/nn/ops.h; each op computes its value immediately (eager) and records
// itself. backward(loss) walks the record in reverse and ACCUMULATES gradients into every leaf
// that needs one: Parameter::grad for params (accumulates across calls, PyTorch style),
// Tape::grad(v) for inputs created with requiresGrad.
//
//   lm::nn::Tape tape;
//   Var x = tape.constant(batch);               // no gradient
//   Var y = lm::nn::linear(x, tape.param(*W), tape.param(*b));
//   Var loss = lm::nn::mean(lm::nn::square(y - tape.constant(target)));
//   tape.backward(loss);                        // W->grad, b->grad now hold dloss/d·
//
// No global state: one Tape per computation; two threads may use two tapes (and must not share
// one). backward writes Parameter::grad, so two threads that backpropagate through the SAME
// Parameter at the same time race: give each thread its own Parameter copies (or only read
// parameters with tape.constant(p.value)). clear() forgets the graph but keeps every buffer, so
// rebuilding the same graph in a training loop does not allocate. Var handles are invalid after
// clear().
//
// Custom operations (hand-written forward and backward, e.g. body skinning, SDF lookup): derive
// from CustomOp and call Tape::custom(op, inputs):
//
//   struct Cube : lm::nn::CustomOp {                       // y = x³ elementwise
//     std::string name() const override { return "cube"; }
//     void forward(const std::vector<const Tensor*>& in, Tensor& out) override {
//       out.resize(in[0]->shape);
//       out.data = in[0]->data.array().cube().matrix();
//     }
//     void backward(const std::vector<const Tensor*>& in, const Tensor&, const Tensor& dOut,
//                   const std::vector<Tensor*>& dIn) override {
//       if (dIn[0]) dIn[0]->data.array() += 3.f * in[0]->data.array().square() * dOut.data.array();
//     }
//   };
//   Var y = tape.custom(std::make_shared<Cube>(), {x});
//
// An op with several results returns them concatenated along the last axis; callers slice().
// Check a new op's backward with finite differences as tests/nn_gradcheck.h does.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "longmotion/nn/params.h"
#include "longmotion/nn/tensor.h"

namespace lm::nn {

class Tape;

/// Handle to a value on a tape. Cheap to copy. Default-constructed = "none" (e.g. no bias).
struct Var {
  Tape* tape = nullptr;
  int id = -1;
  bool valid() const { return tape != nullptr && id >= 0; }
  const Tensor& value() const;   ///< the forward value
  const Shape& shape() const;
  const Tensor& grad() const;    ///< gradient after Tape::backward (see Tape::grad)
};

/// A user operation with hand-written forward and backward.
///
/// Contract:
///  - forward(inputs, out): compute the output from the input values; must size it with
///    out.resize(shape). Called once, immediately, by Tape::custom. The op object may keep what
///    backward needs (workspace, saved intermediates): use one object per call when it does.
///  - backward(inputs, out, dOut, dInputs): ACCUMULATE (+=) dL/d(input i) into *dInputs[i],
///    which is already sized like input i; dInputs[i] is nullptr when input i needs no gradient.
///    Called at most once per Tape::backward, after every consumer of `out` has run.
///  - Neither may keep pointers to the tensors beyond the call (buffers are reused).
/// Test a custom op with lm::nn::gradCheck-style finite differences (tests/test_nn_ops.cpp shows how).
class CustomOp {
 public:
  virtual ~CustomOp() = default;
  virtual std::string name() const = 0;
  virtual void forward(const std::vector<const Tensor*>& inputs, Tensor& out) = 0;
  virtual void backward(const std::vector<const Tensor*>& inputs, const Tensor& out,
                        const Tensor& dOut, const std::vector<Tensor*>& dInputs) = 0;
};

namespace detail {
/// One recorded operation (internal; exposed so the op implementations can live in their own files).
struct Node {
  int op = 0;
  Tensor value;
  Tensor grad;
  Parameter* param = nullptr;     ///< for param leaves: value/grad live in the Parameter
  const Tensor* ref = nullptr;    ///< for constantRef leaves: the value lives there
  std::vector<int> inputs;
  float f[2] = {0, 0};
  int i[4] = {0, 0, 0, 0};
  Mat aux;                        ///< saved intermediates for backward
  std::vector<int> iaux;
  std::shared_ptr<CustomOp> custom;
  bool requiresGrad = false;
  bool reached = false;           ///< received a gradient in the current backward pass
};
}  // namespace detail

class Tape {
 public:
  Tape();
  ~Tape();
  Tape(const Tape&) = delete;
  Tape& operator=(const Tape&) = delete;

  /// A value without gradient (data, targets). Copied onto the tape.
  Var constant(const Tensor& t);
  /// A value without gradient, read in place (no copy): t must outlive this graph and stay
  /// unchanged until its backward has run (e.g. frozen weights re-used on every tape rebuild).
  Var constantRef(const Tensor& t);
  /// A leaf whose gradient is wanted: read it with grad(v) after backward.
  Var input(const Tensor& t, bool requiresGrad = true);
  /// A parameter leaf: reads p.value in place (no copy; p must outlive this graph), and backward
  /// accumulates into p.grad (resized to p.value's shape and zeroed if it did not match).
  /// A frozen parameter (trainable = false) still receives its gradient.
  Var param(Parameter& p);
  /// Records a custom op; runs op->forward now. Throws lm::Error if an input is from another tape.
  Var custom(std::shared_ptr<CustomOp> op, const std::vector<Var>& inputs);

  const Tensor& value(Var v) const;
  /// Gradient of the last backward pass w.r.t. v (zero-filled if v was not reached; for a
  /// param, the Parameter's accumulated grad).
  const Tensor& grad(Var v) const;

  /// Reverse pass from a 1-element output (seed 1). Throws lm::Error if loss has more elements.
  void backward(Var loss);
  /// Reverse pass from any output with an explicit seed dL/dout (same shape as out).
  void backward(Var out, const Tensor& seed);
  /// The same, taking the seed's storage instead of copying it (a large seed, e.g. the motion
  /// optimizer's per-vertex gradient, is neither zero-filled nor added): afterwards `seed` has
  /// out's shape and unspecified values, and its buffer is reused by the next call.
  void backwardSwap(Var out, Tensor& seed);

  /// Forgets the graph, keeps buffers for reuse. Invalidates all Vars of this tape.
  void clear();
  int size() const { return count_; }

  // ---- internal, for op implementations (core/src/nn_ops*.cpp)
  detail::Node& node(int id) { return *nodes_[id]; }
  const detail::Node& node(int id) const { return *nodes_[id]; }
  /// Appends a node of the given op with output shape; value resized (contents unspecified).
  int newNode(int op, const Shape& shape, bool requiresGrad);
  const Tensor& val(int id) const;
  /// Gradient buffer of node id for accumulation (zeroed on first touch in a pass).
  Tensor& gradAcc(int id);
  /// Like gradAcc, but on first touch skips the zeroing and sets assign = true: the caller must
  /// then WRITE every element (=) instead of accumulating (+=). Saves a memset per node.
  Tensor& gradOut(int id, bool& assign);
  bool needsGrad(int id) const { return nodes_[id]->requiresGrad; }
  /// Throws lm::Error "<what>: input is not from this tape / is none" if v is unusable here.
  void check(Var v, const char* what) const;

 private:
  bool beginBackward(Var out, const Tensor& seed);  // checks, clears `reached`; false: nothing to do
  void reverse(int outId);  // the reverse sweep of backward, from a seeded output
  std::vector<std::unique_ptr<detail::Node>> nodes_;
  int count_ = 0;
  mutable Tensor zeroGrad_;  ///< returned by grad() for unreached nodes
};

}  // namespace lm::nn
