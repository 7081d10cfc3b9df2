#pragma once
/// \file
/// `ceres::Manifold` of the 19-number vehicle state. It calls exactly the state
/// type's ⊞ / ⊟ (right perturbation on the rotation), so the smoother and the EKF
/// share one error-state definition. Its PlusJacobian is the true derivative of
/// ⊞ (not the fake [I;0] of some peers), so Ceres' GradientChecker accepts it.
///
/// With x = (p, v, q, ω, b_g, b_a) and δ = (δp, δv, δθ, δω, δb_g, δb_a):
/// \f[ x \boxplus \delta = (p + \delta p,\; v + \delta v,\; q \otimes \mathrm{Exp}(\delta\theta),\;
///     \omega + \delta\omega,\; b_g + \delta b_g,\; b_a + \delta b_a), \f]
/// \f$ y \boxminus x \f$ its inverse, with \f$ \delta\theta = \mathrm{Log}(q_x^{-1} \otimes q_y) \f$.

#include <ceres/manifold.h>

namespace vif {

class StateManifold : public ceres::Manifold {
 public:
  int AmbientSize() const override;
  int TangentSize() const override;
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override;
  bool PlusJacobian(const double* x, double* jacobian) const override;
  bool Minus(const double* y, const double* x, double* y_minus_x) const override;
  bool MinusJacobian(const double* x, double* jacobian) const override;
};

}  // namespace vif
