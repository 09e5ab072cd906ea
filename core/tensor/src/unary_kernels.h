// Vectorised activation formulas shared by the unary ops and the fused Linear+GELU.
#pragma once

#include <Eigen/Core>
#include <unsupported/Eigen/SpecialFunctions>

namespace wla3::tensor::internal {

inline constexpr float kInvSqrt2 = 0.70710678118654752f;
inline constexpr float kInvSqrt2Pi = 0.39894228040143268f;

template <typename A>
auto GeluForward(const A& v) {
  return 0.5f * v * (1.0f + (v * kInvSqrt2).erf());
}
// d/dx [0.5 x (1 + erf(x/sqrt2))] = Phi(x) + x phi(x).
template <typename A>
auto GeluDerivative(const A& v) {
  return 0.5f * (1.0f + (v * kInvSqrt2).erf()) + v * kInvSqrt2Pi * (-0.5f * v.square()).exp();
}
// 0.5 (1 + tanh(x/2)) is sigmoid(x) and is stable for every x.
template <typename A>
auto SigmoidOf(const A& v) {
  return 0.5f * (1.0f + (0.5f * v).tanh());
}

}  // namespace wla3::tensor::internal
