#include "vif/factors/process_factor.h"

#include <Eigen/Cholesky>
#include <cmath>
#include <string>

#include "vif/core/error.h"

namespace vif {

ProcessFactor::ProcessFactor(const ProcessModelParams& params, const BodyImu<double>& u, double dt, const State& x_lin)
    : ProcessFactor(params, std::vector<ImuStep>{ImuStep{u, dt}}, x_lin) {}

ProcessFactor::ProcessFactor(const ProcessModelParams& params, std::vector<ImuStep> steps, const State& x_lin)
    : params_(params), steps_(std::move(steps)) {
  if (steps_.empty()) throw EstimatorError("ProcessFactor: no IMU steps between the two states");
  covariance_.setZero();
  State x = x_lin;
  for (size_t s = 0; s < steps_.size(); ++s) {
    const double dt = steps_[s].dt;
    if (!(dt > 0) || !std::isfinite(dt)) {
      throw EstimatorError("ProcessFactor: IMU step " + std::to_string(s) + " has dt = " + std::to_string(dt) +
                           " s (must be > 0)");
    }
    ProcessJacobian F, G;
    x = PropagateState<double>(params_, x, steps_[s].u, dt, &F, &G);
    covariance_ = F * covariance_ * F.transpose() + ProcessNoiseCovariance(params_, dt, G);
    covariance_ = 0.5 * (covariance_ + covariance_.transpose());
  }
  const Eigen::LLT<TangentMatrix> llt(covariance_);
  if (llt.info() != Eigen::Success || !covariance_.allFinite()) {
    throw EstimatorError("ProcessFactor: process-noise covariance is not positive definite");
  }
  sqrt_information_ = llt.matrixL().solve(TangentMatrix::Identity());
}

double ProcessFactor::duration() const {
  double t = 0;
  for (const ImuStep& s : steps_) t += s.dt;
  return t;
}

State ProcessFactor::Predict(const State& x_i, ProcessJacobian* d_pred_d_xi) const {
  State x = x_i;
  if (d_pred_d_xi) d_pred_d_xi->setIdentity();
  ProcessJacobian F_step;
  for (const ImuStep& s : steps_) {
    x = PropagateState<double>(params_, x, s.u, s.dt, d_pred_d_xi ? &F_step : nullptr);
    if (d_pred_d_xi) *d_pred_d_xi = F_step * *d_pred_d_xi;
  }
  return x;
}

bool ProcessFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  using AmbientJacobian = Eigen::Matrix<double, Tangent::kDim, Ambient::kDim, Eigen::RowMajor>;
  const State x_i = State::FromAmbient(parameters[0]);
  const State x_j = State::FromAmbient(parameters[1]);
  const bool want_i = jacobians && jacobians[0];
  const bool want_j = jacobians && jacobians[1];
  ProcessJacobian F;
  const State pred = Predict(x_i, want_i ? &F : nullptr);
  TangentMatrix d_e_d_pred, d_e_d_xj;
  const TangentVector<double> e =
      MinusWithJacobians(x_j, pred, want_j ? &d_e_d_xj : nullptr, want_i ? &d_e_d_pred : nullptr);
  Eigen::Map<TangentVector<double>> r(residuals);
  r = sqrt_information_ * e;
  if (want_i) {
    Eigen::Map<AmbientJacobian> d_r_d_p0(jacobians[0]);
    d_r_d_p0 = sqrt_information_ * d_e_d_pred * F * MinusJacobian(x_i);
  }
  if (want_j) {
    Eigen::Map<AmbientJacobian> d_r_d_p1(jacobians[1]);
    d_r_d_p1 = sqrt_information_ * d_e_d_xj * MinusJacobian(x_j);
  }
  return true;
}

}  // namespace vif
