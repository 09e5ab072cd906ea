// Shape: the dimensions of a row-major tensor of rank 0 to 4.
//
//   Shape s{32, 100, 128};   // rank 3, 409600 elements
//   s.dim(-1) == 128;        // negative axes count from the end
#pragma once

#include <array>
#include <cstdint>
#include <initializer_list>
#include <string>

namespace wla3::tensor {

inline constexpr int kMaxRank = 4;

class Shape {
 public:
  Shape() = default;  // rank 0: a scalar with one element
  Shape(std::initializer_list<int64_t> dims);
  // REQUIRES: 0 <= rank <= kMaxRank, every dim >= 0.
  Shape(const int64_t* dims, int rank);

  int rank() const { return rank_; }
  // REQUIRES: -rank <= axis < rank.
  int64_t dim(int axis) const { return dims_[NormalizeAxis(axis)]; }
  int64_t operator[](int axis) const { return dim(axis); }
  void set_dim(int axis, int64_t value);
  int64_t numel() const;
  // Maps a negative axis to its positive index; CHECK-fails when out of range.
  int NormalizeAxis(int axis) const;

  // The row-major matrix view of the tensor: rows() is the product of all dims but the
  // last (1 for rank 0 and 1), cols() the last dim (1 for rank 0).
  int64_t rows() const;
  int64_t cols() const { return rank_ == 0 ? 1 : dims_[rank_ - 1]; }

  bool operator==(const Shape& other) const;
  bool operator!=(const Shape& other) const { return !(*this == other); }
  std::string ToString() const;  // "[32, 100, 128]"

 private:
  std::array<int64_t, kMaxRank> dims_{1, 1, 1, 1};
  int rank_ = 0;
};

}  // namespace wla3::tensor
