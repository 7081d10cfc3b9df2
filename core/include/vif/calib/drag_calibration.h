#pragma once
/// \file
/// Offline rotor-drag calibration from a log with ground-truth velocity: the drag
/// coefficient k1, the accelerometer x/y biases and the thrust axis in the IMU frame
/// (the tilt part of R_B_I), by least squares of the low-passed body-frame
/// accelerometer x/y against the body-frame velocity (models.md, eq. 6):
/// \f[ S\,R_{BI}\,\bar a_I = -k_1\, S\,R_{BI}\,\bar v_I + b_{xy} + \varepsilon, \qquad
///     S = \begin{bmatrix} 1&0&0\\ 0&1&0 \end{bmatrix}, \quad v_I = R_{WI}^\top v_W \f]
/// where \f$ \bar{(\cdot)} \f$ is the same zero-phase low-pass applied to the IMU
/// samples and to the ground-truth velocity interpolated at the IMU stamps (the model
/// is linear and time-invariant, so filtering both sides keeps it exact and removes
/// vibration).
///
/// The fit:
/// 1. Initial thrust axis \f$ z_B \f$: the direction of the mean low-passed specific
///    force (thrust dominates it; drag averages out over a flight).
/// 2. Joint Gauss-Newton over \f$ (\phi_x, \phi_y, k_1, b_x, b_y) \f$ with
///    \f$ R_{BI} \leftarrow \mathrm{Exp}([\phi_x, \phi_y, 0])\,R_{BI} \f$ (a small tilt of B),
///    residual \f$ r_i = S R_{BI}(\bar a_i + k_1 \bar v_i) - b_{xy} \f$ and analytic Jacobians
///    \f$ \partial r_i/\partial\phi = -S\,[R_{BI}(\bar a_i + k_1\bar v_i)]_\times \f$ (columns x, y),
///    \f$ \partial r_i/\partial k_1 = S R_{BI}\bar v_i \f$, \f$ \partial r_i/\partial b = -I_2 \f$,
///    until the step is below 1e-10. A rotation about \f$ z_B \f$ only rotates the bias
///    (the model is isotropic in x/y), so it is not fitted: the heading of B about the
///    thrust axis comes from a reference R_B_I (e.g. the rig config's, which puts the
///    camera along body x) by projecting its x axis (or its y axis when x is within
///    ~25° of the thrust axis) onto the plane orthogonal to \f$ z_B \f$.
/// 3. Fit quality: R² per axis of the low-passed fit, and the residual standard
///    deviation of the raw (unfiltered) samples under the fitted model, which is the
///    per-sample noise `model.accel_xy_sigma` of the estimators.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstddef>
#include <optional>

#include "vif/core/config.h"
#include "vif/io/json_fwd.h"
#include "vif/io/log_types.h"

namespace vif::calib {

/// What FitDrag does.
struct DragFitOptions {
  double lowpass_cutoff_hz = 2.0;  ///< -3 dB of each pass of the forward-backward first-order low-pass (Hz)
  /// Samples this long at each end of a contiguous stretch of ground truth are dropped,
  /// in units of the filter's time constant 1/(2π f_c), to skip the filter's start-up.
  double edge_time_constants = 5.0;
  /// Heading reference: B's heading about the thrust axis is taken from this R_B_I.
  Eigen::Quaterniond q_B_I_reference = Eigen::Quaterniond::Identity();
  int max_iterations = 50;
  /// Only IMU samples in [t_start_s, t_end_s] from the first IMU sample are used.
  std::optional<double> t_start_s;
  std::optional<double> t_end_s;  ///< see t_start_s
};

/// The fitted drag model and its quality.
struct DragFit {
  double k1 = 0;                                                      ///< rotor-drag coefficient (1/s)
  Eigen::Vector2d bias_xy = Eigen::Vector2d::Zero();                  ///< accelerometer bias x/y in B (m/s²)
  Eigen::Vector2d r2_xy = Eigen::Vector2d::Zero();                    ///< R² of the low-passed fit per axis
  Eigen::Vector2d residual_std_xy = Eigen::Vector2d::Zero();          ///< raw per-sample residual σ (m/s²)
  Eigen::Vector2d lowpass_residual_std_xy = Eigen::Vector2d::Zero();  ///< low-passed residual σ (m/s²)
  Eigen::Vector3d thrust_axis_imu = Eigen::Vector3d::UnitZ();         ///< z_B in I, unit
  Eigen::Quaterniond q_B_I = Eigen::Quaterniond::Identity();          ///< fitted R_B_I (heading: see file comment)
  double k1_std = 0;            ///< standard error of k1 from the low-passed residuals (1/s), optimistic
  double max_speed_xy_m_s = 0;  ///< largest horizontal body speed among the samples used (m/s)
  size_t samples = 0;           ///< IMU samples used
  int iterations = 0;           ///< Gauss-Newton iterations
  double cutoff_hz = 0;         ///< the low-pass cutoff used (Hz)
};

/// Fits the drag model to `log` (IMU + ground truth with velocity).
/// \throws InputError(log.root, 0, why) when the log has no ground truth, too few IMU
/// samples overlap it, or the motion does not make k1 observable (no horizontal speed),
/// and InputError on bad options.
DragFit FitDrag(const FlightLog& log, const DragFitOptions& options = {});

/// JSON form. Keys, in order: k1, bias_xy [2], r2_xy [2], residual_std_xy [2],
/// thrust_axis_imu [3], samples, then k1_std, lowpass_residual_std_xy [2],
/// thrust_axis_angle_to_imu_xyz_deg [3], R_B_I (row-major 9), max_speed_xy_m_s,
/// cutoff_hz, iterations.
json::Value ToJson(const DragFit& fit);

/// `base` with the fit applied: model.k1, imu.q_B_I and model.accel_xy_sigma
/// (\f$ \sqrt{(\sigma_x^2 + \sigma_y^2)/2} \f$ of the raw residuals). The camera stays where it
/// is on the IMU: \f$ R_{BC}' = R_{BI}' R_{BI}^\top R_{BC} \f$, \f$ p_{BC}' = R_{BI}' R_{BI}^\top p_{BC} \f$.
Config ApplyDragFit(const Config& base, const DragFit& fit);

}  // namespace vif::calib
