#include "vif/factors/state_prior_factor.h"

#include <Eigen/Cholesky>

#include "vif/core/error.h"

namespace vif {

StatePriorFactor::StatePriorFactor(const State& x0, const TangentMatrix& sqrt_information)
    : x0_(x0), sqrt_information_(sqrt_information) {
  if (!sqrt_information_.allFinite()) {
    throw EstimatorError("StatePriorFactor: information square root is not finite");
  }
}

std::unique_ptr<StatePriorFactor> StatePriorFactor::FromCovariance(const State& x0, const TangentMatrix& P0) {
  const double asym = (P0 - P0.transpose()).cwiseAbs().maxCoeff();
  if (!P0.allFinite() || asym > 1e-9 * P0.cwiseAbs().maxCoeff()) {
    throw EstimatorError("StatePriorFactor: prior covariance is not finite and symmetric");
  }
  const Eigen::LLT<TangentMatrix> llt(0.5 * (P0 + P0.transpose()));
  if (llt.info() != Eigen::Success) {
    throw EstimatorError("StatePriorFactor: prior covariance is not positive definite");
  }
  return std::make_unique<StatePriorFactor>(x0, llt.matrixL().solve(TangentMatrix::Identity()));
}

bool StatePriorFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const State x = State::FromAmbient(parameters[0]);
  const bool want = jacobians && jacobians[0];
  TangentMatrix d_e_d_x;
  const TangentVector<double> e = MinusWithJacobians(x, x0_, want ? &d_e_d_x : nullptr, nullptr);
  Eigen::Map<TangentVector<double>> r(residuals);
  r = sqrt_information_ * e;
  if (want) {
    Eigen::Map<Eigen::Matrix<double, Tangent::kDim, Ambient::kDim, Eigen::RowMajor>> d_r_d_p0(jacobians[0]);
    d_r_d_p0 = sqrt_information_ * d_e_d_x * MinusJacobian(x);
  }
  return true;
}

}  // namespace vif
