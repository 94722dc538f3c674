// longmotion nn — umbrella header: tensors, tape and ops, layers, optimizers, safetensors.
// Overview: build a graph on a Tape from parameters/inputs with ops, call
// Tape::backward(loss), step an Adam optimizer; save/load the ParamStore as safetensors.
#pragma once
#include "longmotion/nn/layers.h"
#include "longmotion/nn/ops.h"
#include "longmotion/nn/optim.h"
#include "longmotion/nn/params.h"
#include "longmotion/nn/safetensors.h"
#include "longmotion/nn/tape.h"
#include "longmotion/nn/tensor.h"
