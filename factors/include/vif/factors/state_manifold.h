#pragma once
/// \file
/// `ceres::Manifold` of the 19-number vehicle state. It calls exactly the state
/// type's ⊞ / ⊟ (right perturbation on the rotation), so the smoother and the EKF
/// share one error-state definition. Its PlusJacobian is the true derivative of
/// ⊞ (not the fake [I;0] of some peers), so Ceres' GradientChecker accepts it.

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
