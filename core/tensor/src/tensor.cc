#include "wla3/tensor/tensor.h"

#include <cstdlib>
#include <cstring>
#include <mutex>
#include <unordered_map>

#include "tensor_impl.h"
#include "wla3/tensor/leaf_watch.h"

namespace wla3::tensor {
namespace internal {
namespace {

// Buffers are recycled by exact size: a training step allocates the same shapes every
// iteration, so after the first step every allocation is a pool hit. Fresh pages from
// the OS cost ~9 us per 4 KiB here (PLATFORM.md), more than most ops themselves.
class FloatPool {
 public:
  float* Take(size_t n) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      auto it = free_.find(n);
      if (it != free_.end() && !it->second.empty()) {
        float* p = it->second.back();
        it->second.pop_back();
        held_bytes_ -= n * sizeof(float);
        return p;
      }
    }
    const size_t bytes = ((std::max<size_t>(n, 1) * sizeof(float) + 63) / 64) * 64;
    void* p = std::aligned_alloc(64, bytes);
    WLA3_CHECK(p != nullptr) << "out of memory allocating " << bytes << " bytes";
    return static_cast<float*>(p);
  }
  void Give(float* p, size_t n) {
    std::lock_guard<std::mutex> lock(mu_);
    free_[n].push_back(p);
    held_bytes_ += n * sizeof(float);
  }
  size_t held_bytes() {
    std::lock_guard<std::mutex> lock(mu_);
    return held_bytes_;
  }
  void Release() {
    std::lock_guard<std::mutex> lock(mu_);
    for (auto& [n, list] : free_) {
      for (float* p : list) std::free(p);
    }
    free_.clear();
    held_bytes_ = 0;
  }

 private:
  std::mutex mu_;
  std::unordered_map<size_t, std::vector<float*>> free_;
  size_t held_bytes_ = 0;
};

FloatPool& Pool() {
  static FloatPool* pool = new FloatPool();  // never destroyed: tensors may outlive main
  return *pool;
}

thread_local Tape* current_tape = nullptr;
thread_local bool no_grad = false;

}  // namespace

std::shared_ptr<float> AllocateFloats(size_t n) {
  float* p = Pool().Take(n);
  return std::shared_ptr<float>(p, [n](float* q) { Pool().Give(q, n); });
}

Tensor NewTensor(const Shape& shape) {
  auto impl = std::make_shared<TensorImpl>();
  impl->shape = shape;
  impl->data_owner = AllocateFloats(size_t(shape.numel()));
  impl->data = impl->data_owner.get();
  return Tensor(std::move(impl));
}

void Record(Tensor& out, std::initializer_list<const TensorImpl*> inputs,
            std::function<void()> backward) {
  Tape* tape = Tape::Current();
  out.impl()->requires_grad = true;
  for (const TensorImpl* t : inputs) tape->NoteInput(t);
  tape->Push({out.impl(), std::move(backward)});
}

void Record(Tensor& out, const std::vector<ImplPtr>& inputs, std::function<void()> backward) {
  Tape* tape = Tape::Current();
  out.impl()->requires_grad = true;
  for (const ImplPtr& t : inputs) tape->NoteInput(t.get());
  tape->Push({out.impl(), std::move(backward)});
}

float* GradOf(const ImplPtr& t) {
  if (!t->requires_grad) return nullptr;
  if (t->grad == nullptr) {
    const size_t n = size_t(t->shape.numel());
    t->grad_owner = AllocateFloats(n);
    t->grad = t->grad_owner.get();
    std::memset(t->grad, 0, n * sizeof(float));
  }
  return t->grad;
}

std::array<int64_t, 4> Pad4(const Shape& s) {
  std::array<int64_t, 4> d{1, 1, 1, 1};
  for (int i = 0; i < s.rank(); ++i) d[4 - s.rank() + i] = s.dim(i);
  return d;
}

Strided4 BroadcastStrides(const Shape& operand, const Shape& out) {
  const auto od = Pad4(operand);
  const auto outd = Pad4(out);
  Strided4 r;
  int64_t stride = 1;
  for (int i = 3; i >= 0; --i) {
    WLA3_CHECK(od[i] == outd[i] || od[i] == 1)
        << operand.ToString() << " does not broadcast to " << out.ToString();
    r.dims[i] = outd[i];
    r.strides[i] = od[i] == 1 ? 0 : stride;
    stride *= od[i];
  }
  return r;
}

}  // namespace internal

// ---- Tensor -------------------------------------------------------------------------

Tensor Tensor::Empty(const Shape& shape) { return internal::NewTensor(shape); }

Tensor Tensor::Zeros(const Shape& shape, bool requires_grad) {
  return Full(shape, 0.0f, requires_grad);
}

Tensor Tensor::Full(const Shape& shape, float value, bool requires_grad) {
  Tensor t = internal::NewTensor(shape);
  std::fill(t.data(), t.data() + t.numel(), value);
  t.impl_->requires_grad = requires_grad;
  return t;
}

Tensor Tensor::FromVector(const Shape& shape, const std::vector<float>& values,
                          bool requires_grad) {
  WLA3_CHECK_EQ(int64_t(values.size()), shape.numel()) << shape.ToString();
  Tensor t = internal::NewTensor(shape);
  std::copy(values.begin(), values.end(), t.data());
  t.impl_->requires_grad = requires_grad;
  return t;
}

Tensor Tensor::Scalar(float value, bool requires_grad) {
  return Full(Shape(), value, requires_grad);
}

Tensor Tensor::Wrap(const Shape& shape, float* data, float* grad, bool requires_grad,
                    LeafTag leaf) {
  WLA3_CHECK(data != nullptr || shape.numel() == 0);
  auto impl = std::make_shared<internal::TensorImpl>();
  impl->shape = shape;
  impl->data = data;
  impl->grad = grad;
  impl->requires_grad = requires_grad;
  impl->leaf = leaf;
  return Tensor(std::move(impl));
}

std::vector<float> Tensor::ToVector() const { return {data(), data() + numel()}; }

std::vector<float> Tensor::GradToVector() const {
  if (grad() == nullptr) return std::vector<float>(size_t(numel()), 0.0f);
  return {grad(), grad() + numel()};
}

float Tensor::item() const {
  WLA3_CHECK_EQ(numel(), 1) << shape().ToString();
  return data()[0];
}

Tensor Tensor::Detach() const {
  auto impl = std::make_shared<internal::TensorImpl>();
  impl->shape = impl_->shape;
  impl->data_owner = impl_->data_owner;
  impl->data = impl_->data;
  return Tensor(std::move(impl));
}

Tensor Tensor::Clone() const {
  Tensor t = internal::NewTensor(shape());
  std::copy(data(), data() + numel(), t.data());
  return t;
}

// ---- Tape ---------------------------------------------------------------------------

Tape::Tape() : previous_(internal::current_tape) {
  internal::current_tape = this;
  LeafWatch* w = LeafWatchScope::Current();
  if (w != nullptr && w->tape() == nullptr) Watch(w);
}

Tape::~Tape() {
  WLA3_CHECK(internal::current_tape == this) << "tapes must be destroyed in reverse order";
  internal::current_tape = previous_;
  Watch(nullptr);
}

void Tape::Watch(LeafWatch* watch) {
  if (watch == watch_) return;
  if (watch_ != nullptr) {
    watch_->Reset();
    watch_->tape_ = nullptr;
    watch_->binding_ = nullptr;
    watch_ = nullptr;
  }
  if (watch == nullptr) return;
  WLA3_CHECK(entries_.empty()) << "Tape::Watch after ops were recorded";
  WLA3_CHECK(watch->tape_ == nullptr) << "the LeafWatch is bound to another tape";
  watch->Reset();
  watch->tape_ = this;
  watch->binding_ = &watch_;
  watch_ = watch;
}

void Tape::NoteWatchedInput(const internal::TensorImpl& input) {
  watch_->NoteUse(input.leaf.group, input.leaf.index, input.requires_grad,
                  static_cast<int64_t>(entries_.size()));
}

Tape* Tape::Current() { return internal::current_tape; }

void Tape::Backward(const Tensor& loss) {
  WLA3_CHECK_EQ(loss.numel(), 1) << "Backward(loss) needs a scalar; got "
                                 << loss.shape().ToString();
  Backward(loss, {1.0f});
}

void Tape::Backward(const Tensor& output, const std::vector<float>& output_grad) {
  WLA3_CHECK_EQ(int64_t(output_grad.size()), output.numel());
  float* g = internal::GradOf(output.impl());
  if (g != nullptr) {
    for (size_t i = 0; i < output_grad.size(); ++i) g[i] += output_grad[i];
  }
  RunBackward();
}

void Tape::RunBackward() {
  for (size_t i = entries_.size(); i-- > 0;) {
    Entry& e = entries_[i];
    // An op whose output never received a gradient does not contribute.
    if (e.output->grad != nullptr) e.backward();
    // Free activations as soon as they are no longer needed.
    e.backward = nullptr;
    e.output.reset();
    if (watch_ != nullptr) watch_->ReportUpTo(static_cast<int64_t>(i));
  }
  entries_.clear();
  if (watch_ != nullptr) watch_->FinishPass();
}

void Tape::Clear() {
  entries_.clear();
  if (watch_ != nullptr) watch_->Reset();
}

NoGradGuard::NoGradGuard() : previous_(internal::no_grad) { internal::no_grad = true; }
NoGradGuard::~NoGradGuard() { internal::no_grad = previous_; }
bool NoGradGuard::Active() { return internal::no_grad; }

size_t PooledBytes() { return internal::Pool().held_bytes(); }
void ReleasePooledMemory() { internal::Pool().Release(); }

}  // namespace wla3::tensor
