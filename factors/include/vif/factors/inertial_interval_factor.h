#pragma once
/// \file
/// The smoother's residual over an interval of IMU steps between two kept vehicle
/// states that also carries the gyro and accel-drag readings taken at the IMU stamps
/// strictly inside the interval, so a state rate below the IMU rate throws no
/// measurement away. A thin wrapper of the EKF's own calls (core/): PropagateState,
/// ProcessNoiseCovariance, GyroMeasurement, AccelDragMeasurement and UpdateVehicleState.

#include <ceres/cost_function.h>

#include <Eigen/Core>
#include <array>
#include <mutex>
#include <vector>

#include "vif/core/process_model.h"
#include "vif/core/state.h"
#include "vif/factors/process_factor.h"

namespace vif {

/// Gyro and accel-x/y readings (rotated into B) at the stamp reached after IMU step
/// `after_step` (0-based) of an interval.
struct IntervalReading {
  int after_step = 0;
  Eigen::Vector3d w_B = Eigen::Vector3d::Zero();     ///< rad/s
  Eigen::Vector2d a_xy_B = Eigen::Vector2d::Zero();  ///< m/s²
};

/// Noise of the interval's readings (the same σ as GyroFactor and AccelDragFactor).
struct IntervalReadingNoise {
  double gyro_sigma_rad_s = 0;  ///< per axis, discrete
  double accel_xy_sigma_m_s2 = 0;
  double k1 = 0;  ///< rotor-drag coefficient (1/s) of the accel-drag model
};

/// Between kept states \f$ x_i, x_j \f$ over IMU steps \f$ f_1..f_k \f$ with readings
/// \f$ z_m = (\omega^m, a^m_{xy}) \f$ after steps \f$ s_m < k \f$: the joint density
/// \f$ p(z, x_j \mid x_i) = \prod_m p(z_m \mid z_{<m}, x_i)\; p(x_j \mid z, x_i) \f$, computed by
/// the EKF's own recursion run from \f$ x_i \f$ (conditional on it, so \f$ P_0 = 0 \f$):
/// \f[ \tilde x \leftarrow f_s(\tilde x),\qquad \text{at a reading:}\quad
///     \nu_m = z_m - h(\tilde x),\quad \tilde x \leftarrow \tilde x \boxplus K_m \nu_m, \f]
/// \f$ h = [h_g; h_a] \f$ = GyroMeasurement, AccelDragMeasurement (core/imu_models.h), ending at
/// \f$ \tilde x_j(x_i) \f$. The whitened innovations \f$ r_z(x_i) = [L_m^{-1}\nu_m(x_i)]_m \f$
/// (\f$ S_m = L_m L_m^\top \f$) depend on \f$ x_i \f$ alone; they are linearised once, along
/// `x_lin` (the first estimate of \f$ x_i \f$): \f$ r_z \approx r_{z,0} + J_{z,0}\,\delta_i \f$,
/// \f$ \delta_i = x_i \boxminus x_{lin} \f$, and when 5M > 18 a QR \f$ J_{z,0} = Q_1 A \f$ replaces
/// them by \f$ A\,\delta_i + Q_1^\top r_{z,0} \f$ (18 rows; the constant
/// \f$ \tfrac12\|(I - Q_1Q_1^\top) r_{z,0}\|^2 \f$ is left out of the cost), which changes neither
/// the information nor the gradient at `x_lin`. Residual (dimensionless, 18 + min(5M, 18) rows):
/// \f[ r = \begin{bmatrix} L_j^{-1}\,(x_j \boxminus \tilde x_j(x_i)) \\ A\,\delta_i + c
///     \end{bmatrix},\qquad P_j = L_j L_j^\top. \f]
/// The gains \f$ K_m \f$, innovation covariances \f$ S_m = H_m P H_m^\top + R \f$ and the end
/// covariance \f$ P_j \f$ come from the covariance recursion (PropagateState,
/// ProcessNoiseCovariance, UpdateVehicleState) run ONCE, at construction, from `x_lin`, and
/// are held fixed; the mean recursion, hence \f$ \tilde x_j(x_i) \f$, is evaluated exactly at
/// the current \f$ x_i \f$. For a linear model this is exactly the IMU-rate chain with its
/// inner states marginalised. Unlike a linearisation along the bare prediction
/// \f$ f_k\circ\dots\circ f_1(x_i) \f$ (which holds the random-walk angular rate constant
/// while the gyro shows it moving), the recursion follows the readings, so its
/// linearisation stays accurate over a whole camera interval.
///
/// Jacobians (tangent, right perturbation) by the chain rule through the recursion,
/// \f$ D = \partial\tilde x/\partial\delta x_i \f$: \f$ D \leftarrow F_s D \f$ at a step;
/// \f$ \partial\nu_m/\partial\delta x_i = -H_m D \f$ and
/// \f$ D \leftarrow (A_x - A_a K_m H_m) D \f$ at an update \f$ \tilde x \boxplus a \f$, with
/// \f$ A_x, A_a \f$ the identity except \f$ \mathrm{Exp}(a_\theta)^\top \f$ and \f$ J_r(a_\theta) \f$
/// on the rotation block; \f$ \partial r_x/\partial\delta x_i = L_j^{-1}\,\partial(x_j\boxminus
/// \tilde x_j)/\partial\delta\tilde x_j\, D \f$, \f$ \partial r_x/\partial\delta x_j = L_j^{-1}\,
/// \partial(x_j\boxminus\tilde x_j)/\partial\delta x_j \f$ (MinusWithJacobians),
/// \f$ \partial r_z/\partial\delta x_i = A\,\partial\delta_i/\partial\delta x_i \f$; returned as
/// ambient \f$ J_t\,\f$MinusJacobian(x). Parameter blocks: the two 19-number states
/// (StateManifold). With no readings the factor is exactly ProcessFactor.
class InertialIntervalFactor : public ceres::CostFunction {
 public:
  /// Throws EstimatorError when `steps` is empty, a dt <= 0, a reading's step is not
  /// inside the interval (0 <= after_step < k-1, increasing), a σ is not > 0, or Σ is
  /// not positive definite.
  InertialIntervalFactor(const ProcessModelParams& params, std::vector<ImuStep> steps,
                         std::vector<IntervalReading> readings, const IntervalReadingNoise& noise, const State& x_lin);

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

  /// \f$ \tilde x_j(x_i) \f$: the recursion's mean at the end of the interval.
  State Predict(const State& x_i) const;
  /// The IMU steps integrated between \f$ x_i \f$ and \f$ x_j \f$.
  const std::vector<ImuStep>& steps() const { return steps_; }
  /// The readings carried (at the stamps strictly inside the interval).
  const std::vector<IntervalReading>& readings() const { return readings_; }

 private:
  ProcessModelParams params_;
  std::vector<ImuStep> steps_;
  std::vector<IntervalReading> readings_;
  State x_lin_;
  double k1_ = 0;
  TangentMatrix sqrt_information_x_;                             ///< \f$ L_j^{-1} \f$, lower triangular
  std::vector<Eigen::Matrix<double, Tangent::kDim, 5>> gains_;   ///< \f$ K_m \f$
  std::vector<Eigen::Matrix<double, 5, 5>> sqrt_information_z_;  ///< \f$ L_m^{-1} \f$, lower triangular
  /// \f$ A \f$ (min(5M, 18) x 18, upper triangular after compression) and \f$ c \f$.
  Eigen::Matrix<double, Eigen::Dynamic, Tangent::kDim> reading_jacobian_;
  Eigen::VectorXd reading_offset_;

  /// The last \f$ x_i \f$ the Jacobian recursion ran from, its \f$ \tilde x_j \f$ and \f$ D \f$. The
  /// window evaluates each factor again at the same point (the covariance after a solve,
  /// the next image's first iteration), and the recursion is most of the cost; a reuse
  /// is bit-for-bit the same result.
  struct JacobianCache {
    bool valid = false;
    std::array<double, Ambient::kDim> x_i{};
    State x_end;
    TangentMatrix D;
  };
  mutable std::mutex cache_mutex_;
  mutable JacobianCache cache_;

  /// The mean recursion from x_i: \f$ \tilde x_j \f$, the whitened innovations (5M) and,
  /// when `D` is given, \f$ D = \partial\tilde x_j/\partial\delta x_i \f$ and the innovations'
  /// tangent Jacobian (5M x 18).
  State Run(const State& x_i, Eigen::VectorXd* r_z, TangentMatrix* D, Eigen::MatrixXd* d_rz_d_xi) const;
};

}  // namespace vif
