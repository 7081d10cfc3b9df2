#pragma once
/// \file
/// Continuous-time quadrotor dynamics with rotor drag, an RK4 integrator and a
/// geometric tracking controller: the "truth" of the flight simulator.
///
/// Deliberately independent of the estimator's process model
/// (vif/core/process_model.h): different state (velocity in W, rotation matrix
/// dynamics), different integrator, so simulator-based accuracy tests are not
/// circular. Frames: W world (z up, \f$ g_W = [0, 0, -9.81] \f$), B thrust-aligned
/// body (z along thrust).
///
/// \f[ \dot p_W = v_W,\quad
///     \dot v_W = R_{WB}\,(c\,e_3 + f_B) + g_W,\quad
///     f_B = -k_1\,[v_{B,x},\ v_{B,y},\ 0]^T,\ v_B = R_{WB}^T v_W, \f]
/// \f[ \dot q_{WB} = \tfrac12\, q_{WB} \otimes [0, \omega_B],\quad \dot\omega_B = \alpha_B \f]
/// with inputs the mass-normalised collective thrust \f$ c \f$ (m/s²) and the
/// body angular acceleration \f$ \alpha_B \f$ (rad/s²).

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "vif/sim/reference.h"

namespace vif::sim {

/// Standard gravity (m/s²); \f$ g_W = [0, 0, -kGravity] \f$.
inline constexpr double kGravity = 9.81;

/// Rigid-body state of the simulated vehicle.
struct RigidBodyState {
  Eigen::Vector3d p_W_B = Eigen::Vector3d::Zero();            ///< body origin in W (m)
  Eigen::Vector3d v_W = Eigen::Vector3d::Zero();              ///< body-origin velocity in W (m/s)
  Eigen::Quaterniond q_W_B = Eigen::Quaterniond::Identity();  ///< B to W
  Eigen::Vector3d w_B = Eigen::Vector3d::Zero();              ///< angular velocity of B in B (rad/s)
};

/// Inputs held constant over one integration step.
struct ControlInput {
  double thrust = kGravity;                           ///< c, thrust / mass (m/s²)
  Eigen::Vector3d alpha_B = Eigen::Vector3d::Zero();  ///< angular acceleration (rad/s²)
};

/// Rotor drag per unit mass in B: \f$ f_B = -k_1 [v_{B,x}, v_{B,y}, 0] \f$ (m/s²).
Eigen::Vector3d DragB(double k1, const Eigen::Vector3d& v_B);

/// Specific force in B (what an accelerometer at the body origin, aligned with B,
/// reads without noise or bias): \f$ c\,e_3 + f_B \f$ (m/s²).
Eigen::Vector3d SpecificForceB(const RigidBodyState& x, const ControlInput& u, double k1);

/// Kinematic acceleration \f$ \dot v_W = R_{WB}(c e_3 + f_B) + g_W \f$ (m/s²).
Eigen::Vector3d AccelerationW(const RigidBodyState& x, const ControlInput& u, double k1);

/// One classical fourth-order Runge–Kutta step of length `dt_s` with `u` held
/// constant; the quaternion is integrated as four numbers and renormalised.
RigidBodyState Rk4Step(const RigidBodyState& x, const ControlInput& u, double k1, double dt_s);

/// Gains of the geometric controller (natural frequencies in rad/s, damping ratios).
struct ControllerGains {
  double position_omega = 3.0;
  double position_zeta = 0.9;
  double attitude_omega = 25.0;
  double attitude_zeta = 0.9;
  double min_thrust = 1.0;   ///< m/s²; the rotors cannot pull
  double max_thrust = 40.0;  ///< m/s²
};

/// Desired attitude and its first two derivatives from the flat outputs:
/// \f$ z_B \parallel a - g_W \f$ (drag neglected), \f$ x_B \f$ from yaw, and
/// \f$ \omega, \dot\omega \f$ from jerk and snap via differential flatness.
struct AttitudeReference {
  Eigen::Matrix3d R_W_B = Eigen::Matrix3d::Identity();
  Eigen::Vector3d w_B = Eigen::Vector3d::Zero();      ///< rad/s
  Eigen::Vector3d alpha_B = Eigen::Vector3d::Zero();  ///< rad/s²
  double thrust = kGravity;                           ///< m/s²
};

/// Attitude, rates and angular acceleration of a drag-free flat flight.
/// With \f$ t = a - g_W,\ c = |t|,\ z = t/c \f$ and \f$ h = (j - (z\cdot j) z)/c \f$:
/// \f$ \omega_x = -h\cdot y_B,\ \omega_y = h\cdot x_B,\ \omega_z = \dot\psi\, e_3\cdot z_B \f$;
/// \f$ \dot\omega \f$ by central differences of \f$ \omega \f$ (±0.5 ms) on `ref`.
AttitudeReference FlatAttitude(const Reference& ref, double t_s);

/// Geometric tracking controller (Lee/Mellinger style) with drag feed-forward.
/// Position: \f$ t_W = a_{ref} + K_p (p_{ref}-p) + K_d (v_{ref}-v) - g_W - R f_B \f$,
/// \f$ z_{B,des} = t_W/|t_W| \f$, \f$ c = t_W\cdot R e_3 \f$ (clamped).
/// Attitude: \f$ e_R = \tfrac12 (R_d^T R - R^T R_d)^\vee \f$,
/// \f$ \alpha = -K_R e_R - K_\omega (\omega - R^T R_d \omega_d) + R^T R_d \dot\omega_d \f$.
class GeometricController {
 public:
  /// `ref` must outlive the controller; `k1` is the drag coefficient it compensates (1/s).
  GeometricController(const Reference& ref, double k1, const ControllerGains& gains = {});
  /// The input for state `x` at time `t_s`.
  ControlInput Compute(const RigidBodyState& x, double t_s) const;

 private:
  const Reference& ref_;
  double k1_;
  ControllerGains gains_;
};

/// The state that exactly follows the reference at `t_s` (pose, velocity, rates
/// from FlatAttitude): the simulator starts here so there is no transient.
RigidBodyState StateOnReference(const Reference& ref, double t_s);

}  // namespace vif::sim
