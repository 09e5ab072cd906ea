#include "wla3/tensor/shape.h"

#include <sstream>

#include "wla3/common/check.h"

namespace wla3::tensor {

Shape::Shape(std::initializer_list<int64_t> dims) : Shape(dims.begin(), int(dims.size())) {}

Shape::Shape(const int64_t* dims, int rank) : rank_(rank) {
  WLA3_CHECK(rank >= 0 && rank <= kMaxRank) << "rank " << rank << " not in [0, 4]";
  for (int i = 0; i < rank; ++i) {
    WLA3_CHECK_GE(dims[i], 0);
    dims_[i] = dims[i];
  }
}

int Shape::NormalizeAxis(int axis) const {
  const int a = axis < 0 ? axis + rank_ : axis;
  WLA3_CHECK(a >= 0 && a < rank_) << "axis " << axis << " out of range for " << ToString();
  return a;
}

void Shape::set_dim(int axis, int64_t value) {
  WLA3_CHECK_GE(value, 0);
  dims_[NormalizeAxis(axis)] = value;
}

int64_t Shape::numel() const {
  int64_t n = 1;
  for (int i = 0; i < rank_; ++i) n *= dims_[i];
  return n;
}

int64_t Shape::rows() const {
  int64_t n = 1;
  for (int i = 0; i + 1 < rank_; ++i) n *= dims_[i];
  return n;
}

bool Shape::operator==(const Shape& other) const {
  if (rank_ != other.rank_) return false;
  for (int i = 0; i < rank_; ++i) {
    if (dims_[i] != other.dims_[i]) return false;
  }
  return true;
}

std::string Shape::ToString() const {
  std::ostringstream out;
  out << "[";
  for (int i = 0; i < rank_; ++i) out << (i ? ", " : "") << dims_[i];
  out << "]";
  return out.str();
}

}  // namespace wla3::tensor
