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
/// \circ f_1(x_i) \f$, \f$ s_m < k \f$, the joint error is
/// \f[ e = \begin{bmatrix} e_x \\ e_z \end{bmatrix},\quad e_x = x_j \boxminus \hat x_j,\quad
///     e_z = \begin{bmatrix} \omega^m - h_g(\hat x_m) \\ a^m_{xy} - h_a(\hat x_m) \\ \vdots
///     \end{bmatrix} \ (5M), \f]
/// with Σ its joint covariance given \f$ x_i \f$: the process noise accumulated along the
/// interval (it correlates the readings with one another and with \f$ x_j \f$) plus the
/// readings' own white noise. With \f$ P_0 = 0,\ P_s = F_s P_{s-1} F_s^\top + Q_s \f$ and
/// \f$ C_s = F_s C_{s-1} \f$ (the cross-covariance of the state error with the readings so
/// far), a reading with \f$ H_m = \partial h/\partial\delta x \f$ at step s adds
/// \f$ \mathrm{cov}(\nu_m) = H_m P_s H_m^\top + R \f$, \f$ \mathrm{cov}(\nu_m, \nu_{<m}) = H_m C_s \f$,
/// \f$ \mathrm{cov}(\delta x_s, \nu_m) = P_s H_m^\top \f$. Like ProcessFactor, Σ is evaluated
/// once, at construction along `x_lin` (the first estimate of \f$ x_i \f$), and held fixed.
///
/// Residual (block whitening of e, then compression of the readings' part):
/// with \f$ \Sigma = \begin{bmatrix} P_{xx} & P_{xz} \\ P_{zx} & P_{zz} \end{bmatrix} \f$,
/// \f$ P_{xx} = L_x L_x^\top \f$, \f$ W = L_x^{-1} P_{xz} \f$,
/// \f$ P_{zz} - W^\top W = L_z L_z^\top \f$ (so \f$ L = [L_x, 0;\ W^\top, L_z] \f$ is the
/// Cholesky factor of Σ),
/// \f[ r_x = L_x^{-1} e_x \ (18,\ \text{exact and nonlinear}),\qquad
///     r_z = L_z^{-1}\big(e_{z,0} + J_z\,\delta_i - W^\top r_x\big),\quad
///     \delta_i = x_i \boxminus x_{lin}. \f]
/// FROZEN: the readings' error \f$ e_z \f$ depends on \f$ x_i \f$ only, and is linearised once,
/// at construction, at `x_lin`: \f$ e_{z,0} = e_z(x_{lin}) \f$, \f$ J_z = [-H_m \Phi_m]_m \f$
/// with \f$ \Phi_m = F_{s_m}\cdots F_1 \f$ the propagation Jacobians along `x_lin` (h_g and h_a are
/// linear in the state, so only the \f$ \Phi_m \f$ are frozen). This is the first-estimate
/// linearisation that preintegration's first-order bias correction also makes; \f$ e_x \f$,
/// which ties \f$ x_i \f$ to \f$ x_j \f$, stays exact. \f$ r_z \f$ is affine in
/// \f$ [\delta_i; r_x] \f$: \f$ r_z = A [\delta_i; r_x] + c \f$, A = \f$ L_z^{-1}[J_z, -W^\top] \f$
/// (5M x 36). When 5M > 36, a QR \f$ A = Q_1 R \f$ replaces it by \f$ R [\delta_i; r_x] +
/// Q_1^\top c \f$ (36 rows), which changes neither the information nor the gradient; the
/// constant \f$ \tfrac12 \|(I - Q_1 Q_1^\top) c\|^2 \f$ is dropped from the cost
/// (dropped_cost()). Rows: 18 + min(5M, 36), dimensionless.
///
/// At \f$ x_i = x_{lin} \f$ the residual's value, information \f$ J^\top J \f$ and gradient
/// \f$ J^\top r \f$ equal those of the full \f$ L^{-1} e \f$ (158 rows for M = 28) exactly,
/// up to the dropped constant; away from it the readings' part differs at second order in
/// \f$ \delta_i \f$. With no readings the factor is exactly ProcessFactor.
///
/// Jacobians are the exact derivatives of this r (tangent, right perturbation), with
/// \f$ \Phi = F_k\cdots F_1 \f$ along the current propagation from \f$ x_i \f$:
/// \f$ \partial r_x/\partial\delta x_i = L_x^{-1}\,\partial(x_j\boxminus\hat x_j)/\partial\delta\hat
/// x_j\,\Phi \f$, \f$ \partial r_x/\partial\delta x_j = L_x^{-1}\,\partial(x_j\boxminus\hat
/// x_j)/\partial\delta x_j \f$, \f$ \partial r_z/\partial\delta x_i = A_\delta\,\partial\delta_i/
/// \partial\delta x_i + A_r\,\partial r_x/\partial\delta x_i \f$, \f$ \partial r_z/\partial\delta x_j
/// = A_r\,\partial r_x/\partial\delta x_j \f$ (MinusWithJacobians); returned as ambient
/// \f$ J_t\,\f$MinusJacobian(x). Parameter blocks: the two 19-number states (StateManifold).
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
  /// The fixed joint covariance Σ of the full error \f$ e = [e_x; e_z] \f$ (18 + 5M, tangent
  /// and reading units) from which the whitening is built; the residual itself has
  /// 18 + min(5M, 36) rows.
  const Eigen::MatrixXd& covariance() const { return covariance_; }
  /// The constant \f$ \tfrac12 \|(I - Q_1 Q_1^\top) c\|^2 \f$ left out of the cost by the
  /// compression of the readings' rows (0 when 5M <= 36): the full cost is
  /// \f$ \tfrac12\|r\|^2 + \f$ dropped_cost().
  double dropped_cost() const { return dropped_cost_; }
  /// The IMU steps integrated between \f$ x_i \f$ and \f$ x_j \f$.
  const std::vector<ImuStep>& steps() const { return steps_; }
  /// The readings carried (at the stamps strictly inside the interval).
  const std::vector<IntervalReading>& readings() const { return readings_; }

 private:
  ProcessModelParams params_;
  std::vector<ImuStep> steps_;
  std::vector<IntervalReading> readings_;
  State x_lin_;
  Eigen::MatrixXd covariance_;
  TangentMatrix sqrt_information_x_;  ///< \f$ L_x^{-1} \f$, lower triangular
  /// [A_δ | A_r] (or R after compression), min(5M, 36) x 36.
  Eigen::Matrix<double, Eigen::Dynamic, 2 * Tangent::kDim> reading_jacobian_;
  Eigen::VectorXd reading_offset_;  ///< c (or \f$ Q_1^\top c \f$)
  double dropped_cost_ = 0;
};

}  // namespace vif
