#pragma once
/// \file
/// The smoother's residual over an interval of IMU steps between two kept vehicle
/// states that also carries the gyro and accel-drag readings taken at the IMU stamps
/// strictly inside the interval, so a state rate below the IMU rate throws no
/// measurement away. A thin wrapper of PropagateState, ProcessNoiseCovariance,
/// GyroMeasurement and AccelDragMeasurement (core/).

#include <ceres/cost_function.h>

#include <Eigen/Core>
#include <vector>

#include "vif/core/process_model.h"
#include "vif/core/state.h"
#include "vif/factors/process_factor.h"

namespace vif {

/// Gyro and accel-x/y readings (rotated into B) at the stamp reached after IMU step
/// `after_step` (0-based) of an interval.
struct IntervalReading {
  int after_step = 0;
  Eigen::Vector3d w_B = Eigen::Vector3d::Zero();    ///< rad/s
  Eigen::Vector2d a_xy_B = Eigen::Vector2d::Zero();  ///< m/s²
};

/// Noise of the interval's readings (the same σ as GyroFactor and AccelDragFactor).
struct IntervalReadingNoise {
  double gyro_sigma_rad_s = 0;  ///< per axis, discrete
  double accel_xy_sigma_m_s2 = 0;
  double k1 = 0;  ///< rotor-drag coefficient (1/s) of the accel-drag model
};

/// Between kept states \f$ x_i, x_j \f$ over IMU steps \f$ f_1..f_k \f$, with readings
/// \f$ z_m = (\omega^m, a^m_{xy}) \f$ at the propagated states \f$ \hat x_m = f_{s_m}\circ\dots
/// \circ f_1(x_i) \f$, \f$ s_m < k \f$:
/// \f[ e = \begin{bmatrix} x_j \boxminus \hat x_j \\ \omega^m - h_g(\hat x_m) \\ a^m_{xy} -
///     h_a(\hat x_m) \\ \vdots \end{bmatrix},\qquad r = L^{-1} e,\quad \Sigma = L L^\top, \f]
/// 18 + 5M rows, dimensionless. Σ is the joint covariance of e given \f$ x_i \f$, the
/// process noise accumulated along the interval (it correlates the readings with one
/// another and with \f$ x_j \f$) plus the readings' own white noise:
/// with \f$ P_0 = 0,\ P_s = F_s P_{s-1} F_s^\top + Q_s \f$ and \f$ C_s = F_s C_{s-1} \f$
/// (the cross-covariance of the state error with the readings so far), a reading with
/// \f$ H_m = \partial h/\partial\delta x \f$ at step s adds the rows
/// \f$ \mathrm{cov}(\nu_m) = H_m P_s H_m^\top + R \f$, \f$ \mathrm{cov}(\nu_m, \nu_{<m}) = H_m C_s \f$,
/// \f$ \mathrm{cov}(\delta x_s, \nu_m) = P_s H_m^\top \f$. Like ProcessFactor, Σ is evaluated once,
/// at construction along `x_lin`, and held fixed; with no readings the factor is
/// exactly ProcessFactor.
///
/// Jacobians (tangent, right perturbation), with \f$ \Phi_m = F_{s_m}\cdots F_1 \f$ along the
/// current propagation:
/// \f$ \partial e_x/\partial\delta x_i = \partial(x_j\boxminus\hat x_j)/\partial\delta\hat x_j\,
/// \Phi_k \f$, \f$ \partial e_x/\partial\delta x_j = \partial(x_j\boxminus\hat x_j)/\partial\delta
/// x_j \f$, \f$ \partial e_m/\partial\delta x_i = -H_m(\hat x_m)\,\Phi_m \f$,
/// \f$ \partial e_m/\partial\delta x_j = 0 \f$; returned as ambient \f$ J_t\,\f$MinusJacobian(x).
/// Parameter blocks: the two 19-number states (StateManifold).
class InertialIntervalFactor : public ceres::CostFunction {
 public:
  /// Throws EstimatorError when `steps` is empty, a dt <= 0, a reading's step is not
  /// inside the interval (0 <= after_step < k-1, increasing), a σ is not > 0, or Σ is
  /// not positive definite.
  InertialIntervalFactor(const ProcessModelParams& params, std::vector<ImuStep> steps,
                         std::vector<IntervalReading> readings, const IntervalReadingNoise& noise,
                         const State& x_lin);

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

  /// \f$ \hat x_j = f_k\circ\dots\circ f_1(x_i) \f$.
  State Predict(const State& x_i) const;
  /// The fixed joint covariance Σ of e (tangent and reading units).
  const Eigen::MatrixXd& covariance() const { return covariance_; }
  const std::vector<ImuStep>& steps() const { return steps_; }
  const std::vector<IntervalReading>& readings() const { return readings_; }

 private:
  /// e and, when asked, \f$ \partial e/\partial\delta x_i,\ \partial e/\partial\delta x_j \f$ (tangent).
  void Error(const State& x_i, const State& x_j, Eigen::VectorXd* e, Eigen::MatrixXd* d_e_d_xi,
             Eigen::MatrixXd* d_e_d_xj) const;

  ProcessModelParams params_;
  std::vector<ImuStep> steps_;
  std::vector<IntervalReading> readings_;
  IntervalReadingNoise noise_;
  Eigen::MatrixXd covariance_;
  Eigen::MatrixXd sqrt_information_;  ///< L⁻¹, lower triangular
};

}  // namespace vif
