#include "wla3/tensor/leaf_watch.h"

#include "wla3/common/check.h"

namespace wla3::tensor {
namespace {

thread_local LeafWatch* scope_watch = nullptr;

}  // namespace

LeafWatch::LeafWatch(const void* group, int num_leaves, std::function<void(int)> on_final)
    : group_(group), on_final_(std::move(on_final)) {
  WLA3_CHECK_GE(num_leaves, 0);
  WLA3_CHECK(on_final_ != nullptr) << "LeafWatch needs a callback";
  first_use_.assign(size_t(num_leaves), -1);
  order_.reserve(size_t(num_leaves));
}

LeafWatch::~LeafWatch() {
  if (binding_ != nullptr) *binding_ = nullptr;
}

void LeafWatch::NoteUse(const void* group, int32_t index, bool requires_grad, int64_t entry) {
  if (group != group_ || !requires_grad) return;
  const int32_t i = index;
  if (i < 0 || size_t(i) >= first_use_.size() || first_use_[size_t(i)] >= 0) return;
  first_use_[size_t(i)] = entry;
  order_.push_back(i);  // reserved for every leaf: never allocates
  pending_ = order_.size();
}

void LeafWatch::ReportUpTo(int64_t entry) {
  // order_ ascends by first use and rules run in descending entry order, so the leaves
  // whose earliest use is `entry` are the last ones still pending, in naming order.
  size_t begin = pending_;
  while (begin > 0 && first_use_[size_t(order_[begin - 1])] == entry) --begin;
  for (size_t k = begin; k < pending_; ++k) on_final_(order_[k]);
  pending_ = begin;
}

void LeafWatch::FinishPass() {
  WLA3_CHECK_EQ(pending_, size_t{0}) << "a watched leaf was used by no rule that ran";
  for (size_t i = 0; i < first_use_.size(); ++i) {
    if (first_use_[i] < 0) on_final_(static_cast<int>(i));
  }
  Reset();
}

void LeafWatch::Reset() {
  for (int32_t i : order_) first_use_[size_t(i)] = -1;
  order_.clear();
  pending_ = 0;
}

LeafWatchScope::LeafWatchScope(LeafWatch* watch) : previous_(scope_watch) { scope_watch = watch; }

LeafWatchScope::~LeafWatchScope() { scope_watch = previous_; }

LeafWatch* LeafWatchScope::Current() { return scope_watch; }

}  // namespace wla3::tensor
