#pragma once
/// \file
/// The smoother's process residual between two kept vehicle states, a thin wrapper
/// of the shared discrete model (PropagateState) and its process noise
/// (ProcessNoiseCovariance), the very calls the EKF prediction makes.

#include <ceres/sized_cost_function.h>

#include <vector>

#include "vif/core/process_model.h"
#include "vif/core/state.h"

namespace vif {

/// One IMU interval: the sample u (rotated into B) held over dt seconds.
struct ImuStep {
  BodyImu<double> u;
  double dt = 0;  ///< s, > 0
};

/// Process residual between kept states \f$ x_i \f$ and \f$ x_j \f$ (two 19-number blocks,
/// ambient layout of state.h, both with StateManifold), over \f$ k \ge 1 \f$ IMU steps:
/// \f[ r = L^{-1}\big(x_j \boxminus f_k \circ \dots \circ f_1(x_i)\big),\qquad Q = L L^\top, \f]
/// 18 rows, dimensionless (whitened). \f$ f_s(x) = \f$ PropagateState(params, x, u_s, dt_s).
///
/// Jacobians (tangent, right perturbation), with \f$ \hat x_j = f_k\circ\dots\circ f_1(x_i) \f$
/// and \f$ F = F_k \cdots F_1 \f$ the product of the per-step PropagateState Jacobians
/// evaluated along the current propagation from \f$ x_i \f$:
/// \f[ \partial r/\partial\delta x_i = L^{-1}\, \partial(x_j \boxminus \hat x_j)/\partial\delta\hat
/// x_j\, F,
///     \qquad \partial r/\partial\delta x_j = L^{-1}\, \partial(x_j \boxminus \hat
///     x_j)/\partial\delta x_j \f]
/// (MinusWithJacobians), returned to Ceres as ambient Jacobians \f$ J_t\,\f$MinusJacobian(x).
///
/// Noise: Q is evaluated ONCE, at construction, along the propagation of the given
/// linearisation state `x_lin` (the estimate of \f$ x_i \f$ when the factor is made),
/// and then held fixed: \f$ Q_0 = 0,\ Q \leftarrow F_s Q F_s^\top + G_s \Sigma_s G_s^\top \f$
/// with \f$ F_s, G_s \f$ from PropagateState at the s-th propagated linearisation state and
/// \f$ G_s\Sigma_s G_s^\top \f$ = ProcessNoiseCovariance(params, dt_s, G_s). For one step this is
/// exactly the Q the EKF adds when it predicts from `x_lin`, which is what the
/// filter-equivalence needs; Q's own dependence on the state is not differentiated.
class ProcessFactor : public ceres::SizedCostFunction<Tangent::kDim, Ambient::kDim, Ambient::kDim> {
 public:
  /// One IMU step. Throws EstimatorError when dt <= 0 or Q is not positive definite.
  ProcessFactor(const ProcessModelParams& params, const BodyImu<double>& u, double dt, const State& x_lin);
  /// Several IMU steps between two kept states (lower state rates). Throws EstimatorError
  /// when `steps` is empty, a dt <= 0, or the accumulated Q is not positive definite.
  ProcessFactor(const ProcessModelParams& params, std::vector<ImuStep> steps, const State& x_lin);

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

  /// \f$ \hat x_j = f_k\circ\dots\circ f_1(x_i) \f$, optionally with \f$ F = F_k\cdots F_1 \f$.
  State Predict(const State& x_i, ProcessJacobian* d_pred_d_xi = nullptr) const;
  /// The fixed process-noise covariance Q of \f$ x_j \boxminus \hat x_j \f$ (tangent units).
  const TangentMatrix& covariance() const { return covariance_; }
  /// \f$ L^{-1} \f$ with \f$ Q = L L^\top \f$ (lower triangular).
  const TangentMatrix& sqrt_information() const { return sqrt_information_; }
  /// The IMU steps integrated between \f$ x_i \f$ and \f$ x_j \f$.
  const std::vector<ImuStep>& steps() const { return steps_; }
  /// Total integration time (s).
  double duration() const;

 private:
  ProcessModelParams params_;
  std::vector<ImuStep> steps_;
  TangentMatrix covariance_;
  TangentMatrix sqrt_information_;
};

}  // namespace vif
