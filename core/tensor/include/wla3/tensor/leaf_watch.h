// LeafWatch: tells its owner, while Tape::Backward runs, the moment the gradient of each
// watched leaf is final, so that the gradient can be used (e.g. exchanged with other
// data-parallel ranks) while the rest of the backward pass is still running.
//
//   LeafWatch watch(&arena, num_params, [&](int leaf) { MarkReady(leaf); });
//   LeafWatchScope scope(&watch);      // tapes constructed on this thread now bind it
//   Tape tape;                         // (or: tape.Watch(&watch))
//   Tensor loss = Model(arena.View(0), arena.View(1));  // views tagged {&arena, id}
//   tape.Backward(loss);               // calls MarkReady(1), then MarkReady(0), as
//                                      // each gradient becomes final
//
// Which leaves: tensors made by Tensor::Wrap with a LeafTag whose group is group() and
// whose index is in [0, num_leaves()). Tensors with the same tag are one leaf (a
// parameter viewed twice in one forward pass).
//
// Contract, for every Backward of the bound tape:
//   - on_final(i) is called exactly once for every i in [0, num_leaves()), on the thread
//     running Backward, before Backward returns.
//   - A leaf that requires a gradient and is an input of recorded ops is reported
//     right after the backward rule of the earliest of those ops has run. Rules run in
//     reverse recording order, so no rule that runs later writes the leaf's gradient:
//     it is final when reported. (Every op names the inputs its rule writes:
//     internal::Record.) Leaves first used by the same op are reported in the order
//     that op names them.
//   - The other leaves (never an input of a recorded op on this tape, or not requiring
//     a gradient) are reported after the last rule has run, in ascending index order.
//     Backward did not write their gradients, except the seed when the output itself
//     is a leaf.
//   - Tape::Clear, or destroying the tape before Backward, reports nothing and forgets
//     what was recorded.
// on_final runs between backward rules: it must be quick, must not record ops or run a
// backward pass, and must not destroy the watch or the tape.
//
// Binding: a watch serves one tape at a time (Tape::Watch, or a LeafWatchScope). The
// binding ends when either is destroyed; destruction order does not matter.
// Cost: an unbound tape pays one null test per op input; a bound one a few compares per
// input. Nothing is allocated per op or per backward pass once the watch exists.
// Thread-safety: a watch belongs to the thread of its tape.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

namespace wla3::tensor {

// Why no tensor.h: the tape (tensor.cc) drives the watch, so the watch knows the tape
// only by name and is told each use as plain values, and the two stay apart.
class Tape;

class LeafWatch {
 public:
  // REQUIRES: num_leaves >= 0, on_final callable.
  LeafWatch(const void* group, int num_leaves, std::function<void(int leaf)> on_final);
  ~LeafWatch();
  LeafWatch(const LeafWatch&) = delete;
  LeafWatch& operator=(const LeafWatch&) = delete;

  const void* group() const { return group_; }
  int num_leaves() const { return static_cast<int>(first_use_.size()); }
  // The tape this watch is bound to, or null.
  Tape* tape() const { return tape_; }

 private:
  friend class Tape;
  // Called by the bound tape: an op recorded as entry `entry` names an input with this
  // leaf tag ({group, index}) that does or does not require a gradient.
  void NoteUse(const void* group, int32_t index, bool requires_grad, int64_t entry);
  void ReportUpTo(int64_t entry);  // leaves whose earliest use is `entry`
  void FinishPass();               // the unused leaves, then Reset
  void Reset();

  const void* group_;
  std::function<void(int)> on_final_;
  std::vector<int64_t> first_use_;  // per leaf: index of its earliest entry, -1 none
  std::vector<int32_t> order_;      // leaves in order of first use (ascending entry)
  size_t pending_ = 0;              // order_[0, pending_) not reported yet this pass
  Tape* tape_ = nullptr;
  LeafWatch** binding_ = nullptr;  // the bound tape's pointer to this watch
};

// While alive, every Tape constructed on this thread binds `watch` if the watch is not
// bound already (so a model that makes its own tape need not know about the watch, and
// a nested tape made inside it does not take the watch over). Scopes nest; the
// innermost wins. REQUIRES: `watch` outlives the scope (null: no watch in this scope).
class LeafWatchScope {
 public:
  explicit LeafWatchScope(LeafWatch* watch);
  ~LeafWatchScope();
  LeafWatchScope(const LeafWatchScope&) = delete;
  LeafWatchScope& operator=(const LeafWatchScope&) = delete;
  // The watch of the innermost scope on this thread, or null.
  static LeafWatch* Current();

 private:
  LeafWatch* previous_;
};

}  // namespace wla3::tensor
