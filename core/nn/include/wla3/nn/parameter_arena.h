// ParameterArena: every parameter of a model in ONE flat float buffer, every gradient
// in another of the same layout (as llm.c does). Layers keep a ParamId and get a
// Tensor view (Tensor::Wrap) into the buffers for each forward pass, so optimisers,
// collectives (allreduce of grads()), checkpoints and parameter hashes act on the flat
// buffers and need no knowledge of layers.
//
//   ParameterArena arena(/*seed=*/7);
//   Linear fc(arena, "encoder.fc", 128, 512);   // registers encoder.fc.weight, .bias
//   arena.ZeroGrad();
//   { Tape tape; tape.Backward(MseLoss(fc.Forward(x), y)); }   // grads land in grads()
//   allreduce(arena.grads(), arena.size());                     // e.g. core/collective
//
// Layout: parameters are laid out in registration order, each starting at a multiple
// of 16 floats (64 bytes) so views are SIMD-aligned; padding is zero in both buffers.
// The layout (name -> offset, shape) is a pure function of the registration sequence,
// so identical model code gives identical layouts on every rank.
//
// Initialisation is deterministic: the values of a parameter depend only on the
// arena's seed and the parameter's name, not on registration order or thread.
//
// Freezing: SetFrozen(prefix) marks parameters whose name starts with prefix; their
// views do not require gradients (no gradient is computed or stored, their grad range
// stays zero) and the optimiser skips them. Nothing is copied.
//
// Lifetime and threading: registration happens while building the model; the first
// View() seals the arena (further Add() is a CHECK failure), because views point into
// the buffers. Not thread-safe for mutation; concurrent View() calls are safe.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "wla3/common/status.h"
#include "wla3/tensor/tensor.h"

namespace wla3::nn {

using tensor::Shape;
using tensor::Tensor;

// How a parameter is initialised.
struct Init {
  enum class Kind { kZeros, kOnes, kConstant, kUniform, kNormal };
  Kind kind = Kind::kZeros;
  float a = 0.0f;  // constant value; uniform low; normal mean
  float b = 0.0f;  // uniform high; normal stddev

  static Init Zeros() { return {Kind::kZeros, 0, 0}; }
  static Init Ones() { return {Kind::kOnes, 0, 0}; }
  static Init Constant(float v) { return {Kind::kConstant, v, 0}; }
  static Init Uniform(float low, float high) { return {Kind::kUniform, low, high}; }
  static Init Normal(float mean, float stddev) { return {Kind::kNormal, mean, stddev}; }
};

struct ParamInfo {
  std::string name;  // dotted path, e.g. "blocks.0.attn.qkv.weight"
  Shape shape;
  size_t offset = 0;  // in floats, into data() and grads()
  size_t size = 0;    // shape.numel()
  bool decay = true;  // AdamW applies weight decay (false for biases and norm gains)
  bool frozen = false;
};

using ParamId = int;

class ParameterArena {
 public:
  explicit ParameterArena(uint64_t seed = 0) : seed_(seed) {}
  ParameterArena(const ParameterArena&) = delete;
  ParameterArena& operator=(const ParameterArena&) = delete;

  // Registers a parameter. REQUIRES: name unique, arena not sealed.
  ParamId Add(std::string name, const Shape& shape, const Init& init, bool decay = true);

  // A view on the parameter: shares data() and grads(); requires a gradient unless
  // frozen. Tagged {this, id} (tensor::LeafTag), so a tensor::LeafWatch with group
  // `this` and num_leaves params().size() reports when each parameter's gradient is
  // final during a backward pass. Seals the arena.
  Tensor View(ParamId id) const;
  const ParamInfo& info(ParamId id) const { return params_[size_t(id)]; }
  const std::vector<ParamInfo>& params() const { return params_; }
  // -1 when absent.
  ParamId Find(std::string_view name) const;

  // The flat buffers: size() floats each, parameters at info(id).offset.
  float* data() { return data_.data(); }
  const float* data() const { return data_.data(); }
  float* grads() { return grads_.data(); }
  const float* grads() const { return grads_.data(); }
  size_t size() const { return data_.size(); }
  // Sum of the parameters' sizes (size() minus alignment padding).
  size_t num_parameters() const;
  uint64_t seed() const { return seed_; }

  void ZeroGrad();
  // Marks every parameter whose name starts with `prefix` (all for "") frozen or not;
  // returns how many matched.
  int SetFrozen(std::string_view prefix, bool frozen = true);
  bool sealed() const { return sealed_; }

  // Hash64 of the parameter values (padding is zero, so equal models hash equal).
  uint64_t Hash() const;
  // "name [shape] offset" per line: compared when loading checkpoints; part of their
  // header.
  std::string LayoutString() const;

  // Copies every parameter `n` of `other` into this arena's parameter `prefix + n`
  // when that exists (e.g. a pretrained WLAM into "wlam." of a larger model). Returns
  // how many were copied, or InvalidArgument naming the first shape mismatch (nothing
  // is copied then).
  Expected<int> CopyMatchingFrom(const ParameterArena& other, std::string_view prefix = "");
  // The names of this arena's parameters that have no source `n` in `other` (this name
  // == prefix + n), in registration order: what CopyMatchingFrom would leave as
  // initialised. Empty when the copy covers every parameter.
  std::vector<std::string> MissingFrom(const ParameterArena& other,
                                       std::string_view prefix = "") const;

 private:
  uint64_t seed_;
  std::vector<ParamInfo> params_;
  std::vector<float> data_;
  std::vector<float> grads_;
  mutable bool sealed_ = false;
};

}  // namespace wla3::nn
