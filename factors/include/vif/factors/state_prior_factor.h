#pragma once
/// \file
/// Gaussian prior on one vehicle state (the smoother's initial prior).

#include <ceres/sized_cost_function.h>

#include <memory>

#include "vif/core/state.h"

namespace vif {

/// \f[ r = S\,(x \boxminus x_0),\qquad S^\top S = P_0^{-1} \f]
/// 18 rows, dimensionless; \f$ x_0 \f$ the prior mean, \f$ P_0 \f$ its 18x18 covariance in the
/// right-perturbed tangent space of state.h (m, m/s, rad, rad/s, rad/s, m/s²), S an
/// information square root. One parameter block: the 19-number state (StateManifold).
/// \f$ \partial r/\partial\delta x = S\,\partial(x\boxminus x_0)/\partial\delta x \f$
/// (MinusWithJacobians: \f$ J_r^{-1} \f$ on the rotation block), returned as ambient
/// \f$ J_t\,\f$MinusJacobian(x).
class StatePriorFactor : public ceres::SizedCostFunction<Tangent::kDim, Ambient::kDim> {
 public:
  /// From an information square root S. Throws EstimatorError when S is not finite.
  StatePriorFactor(const State& x0, const TangentMatrix& sqrt_information);
  /// From the covariance: \f$ S = L^{-1} \f$ with \f$ P_0 = L L^\top \f$. Throws EstimatorError
  /// when \f$ P_0 \f$ is not symmetric positive definite.
  static std::unique_ptr<StatePriorFactor> FromCovariance(const State& x0, const TangentMatrix& P0);

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

  /// The prior mean \f$ x_0 \f$.
  const State& mean() const { return x0_; }
  /// The information square root S (\f$ S^\top S = P_0^{-1} \f$).
  const TangentMatrix& sqrt_information() const { return sqrt_information_; }

 private:
  State x0_;
  TangentMatrix sqrt_information_;
};

}  // namespace vif
