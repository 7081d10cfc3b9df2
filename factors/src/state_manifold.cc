#include "vif/factors/state_manifold.h"

#include "vif/core/state.h"

namespace vif {

int StateManifold::AmbientSize() const { return Ambient::kDim; }
int StateManifold::TangentSize() const { return Tangent::kDim; }

bool StateManifold::Plus(const double* x, const double* delta, double* x_plus_delta) const {
  State::FromAmbient(x).Plus(Eigen::Map<const TangentVector<double>>(delta)).ToAmbient(x_plus_delta);
  return true;
}

bool StateManifold::PlusJacobian(const double* x, double* jacobian) const {
  Eigen::Map<Eigen::Matrix<double, Ambient::kDim, Tangent::kDim, Eigen::RowMajor>> J(jacobian);
  J = vif::PlusJacobian(State::FromAmbient(x));
  return true;
}

bool StateManifold::Minus(const double* y, const double* x, double* y_minus_x) const {
  Eigen::Map<TangentVector<double>> d(y_minus_x);
  d = State::FromAmbient(y).Minus(State::FromAmbient(x));
  return true;
}

bool StateManifold::MinusJacobian(const double* x, double* jacobian) const {
  Eigen::Map<Eigen::Matrix<double, Tangent::kDim, Ambient::kDim, Eigen::RowMajor>> J(jacobian);
  J = vif::MinusJacobian(State::FromAmbient(x));
  return true;
}

}  // namespace vif
