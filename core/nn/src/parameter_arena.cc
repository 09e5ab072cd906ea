#include "wla3/nn/parameter_arena.h"

#include <algorithm>
#include <cstring>
#include <sstream>

#include "wla3/common/check.h"
#include "wla3/common/hash.h"
#include "wla3/tensor/rng.h"

namespace wla3::nn {
namespace {
constexpr size_t kAlignFloats = 16;  // 64 bytes

bool StartsWith(std::string_view s, std::string_view prefix) {
  return s.substr(0, prefix.size()) == prefix;
}
}  // namespace

ParamId ParameterArena::Add(std::string name, const Shape& shape, const Init& init, bool decay) {
  WLA3_CHECK(!sealed_) << "ParameterArena::Add(" << name << ") after the first View()";
  WLA3_CHECK(Find(name) < 0) << "parameter " << name << " registered twice";
  ParamInfo p;
  p.name = std::move(name);
  p.shape = shape;
  p.size = size_t(shape.numel());
  p.offset = (data_.size() + kAlignFloats - 1) / kAlignFloats * kAlignFloats;
  p.decay = decay;
  data_.resize(p.offset + p.size, 0.0f);
  grads_.resize(data_.size(), 0.0f);
  float* v = data_.data() + p.offset;
  // The stream depends only on (arena seed, name): adding or reordering other
  // parameters never changes this one's initial values.
  tensor::Rng rng(Hash64(p.name, seed_));
  switch (init.kind) {
    case Init::Kind::kZeros:
      std::fill(v, v + p.size, 0.0f);
      break;
    case Init::Kind::kOnes:
      std::fill(v, v + p.size, 1.0f);
      break;
    case Init::Kind::kConstant:
      std::fill(v, v + p.size, init.a);
      break;
    case Init::Kind::kUniform:
      for (size_t i = 0; i < p.size; ++i) v[i] = init.a + (init.b - init.a) * rng.Uniform();
      break;
    case Init::Kind::kNormal:
      for (size_t i = 0; i < p.size; ++i) v[i] = init.a + init.b * rng.Normal();
      break;
  }
  params_.push_back(std::move(p));
  return ParamId(params_.size() - 1);
}

Tensor ParameterArena::View(ParamId id) const {
  WLA3_CHECK(id >= 0 && size_t(id) < params_.size()) << "bad ParamId " << id;
  sealed_ = true;
  const ParamInfo& p = params_[size_t(id)];
  // Views alias the arena; the const_casts are how a const model exposes trainable
  // memory (the arena is the single owner, see the header).
  float* d = const_cast<float*>(data_.data()) + p.offset;
  float* g = p.frozen ? nullptr : const_cast<float*>(grads_.data()) + p.offset;
  return Tensor::Wrap(p.shape, d, g, !p.frozen, tensor::LeafTag{this, id});
}

ParamId ParameterArena::Find(std::string_view name) const {
  for (size_t i = 0; i < params_.size(); ++i) {
    if (params_[i].name == name) return ParamId(i);
  }
  return -1;
}

size_t ParameterArena::num_parameters() const {
  size_t n = 0;
  for (const ParamInfo& p : params_) n += p.size;
  return n;
}

void ParameterArena::ZeroGrad() { std::fill(grads_.begin(), grads_.end(), 0.0f); }

int ParameterArena::SetFrozen(std::string_view prefix, bool frozen) {
  int n = 0;
  for (ParamInfo& p : params_) {
    if (StartsWith(p.name, prefix)) {
      p.frozen = frozen;
      if (frozen)
        std::fill(grads_.begin() + long(p.offset), grads_.begin() + long(p.offset + p.size), 0.0f);
      ++n;
    }
  }
  return n;
}

uint64_t ParameterArena::Hash() const { return Hash64(data_.data(), data_.size() * sizeof(float)); }

std::string ParameterArena::LayoutString() const {
  std::ostringstream out;
  for (const ParamInfo& p : params_) {
    out << p.name << " " << p.shape.ToString() << " " << p.offset << "\n";
  }
  return out.str();
}

Expected<int> ParameterArena::CopyMatchingFrom(const ParameterArena& other,
                                               std::string_view prefix) {
  std::vector<std::pair<const ParamInfo*, const ParamInfo*>> pairs;
  for (const ParamInfo& src : other.params_) {
    const ParamId id = Find(std::string(prefix) + src.name);
    if (id < 0) continue;
    const ParamInfo& dst = params_[size_t(id)];
    if (dst.shape != src.shape) {
      return Status::InvalidArgument("parameter " + dst.name + " has shape " +
                                     dst.shape.ToString() + " but the source's " + src.name +
                                     " has " + src.shape.ToString());
    }
    pairs.emplace_back(&dst, &src);
  }
  for (const auto& [dst, src] : pairs) {
    std::memcpy(data_.data() + dst->offset, other.data_.data() + src->offset,
                src->size * sizeof(float));
  }
  return int(pairs.size());
}

std::vector<std::string> ParameterArena::MissingFrom(const ParameterArena& other,
                                                     std::string_view prefix) const {
  std::vector<std::string> missing;
  for (const ParamInfo& p : params_) {
    const bool has_prefix = p.name.compare(0, prefix.size(), prefix) == 0;
    if (!has_prefix || other.Find(std::string_view(p.name).substr(prefix.size())) < 0)
      missing.push_back(p.name);
  }
  return missing;
}

}  // namespace wla3::nn
