#include "vif/sim/quadrotor.h"

#include <algorithm>
#include <cmath>

namespace vif::sim {
namespace {

const Eigen::Vector3d kE3 = Eigen::Vector3d::UnitZ();
const Eigen::Vector3d kGravityW(0.0, 0.0, -kGravity);

/// Time derivative of the state, the quaternion part as 4 coefficients (x, y, z, w).
struct Derivative {
  Eigen::Vector3d p_dot;
  Eigen::Vector3d v_dot;
  Eigen::Vector4d q_dot;
  Eigen::Vector3d w_dot;
};

Derivative Evaluate(const RigidBodyState& x, const ControlInput& u, double k1) {
  Derivative d;
  d.p_dot = x.v_W;
  d.v_dot = AccelerationW(x, u, k1);
  const Eigen::Quaterniond w_quat(0.0, x.w_B.x(), x.w_B.y(), x.w_B.z());
  d.q_dot = 0.5 * (x.q_W_B * w_quat).coeffs();
  d.w_dot = u.alpha_B;
  return d;
}

/// x + h·d, with the quaternion advanced as four numbers (renormalised by the caller).
RigidBodyState Advance(const RigidBodyState& x, const Derivative& d, double h) {
  RigidBodyState y;
  y.p_W_B = x.p_W_B + h * d.p_dot;
  y.v_W = x.v_W + h * d.v_dot;
  y.q_W_B.coeffs() = x.q_W_B.coeffs() + h * d.q_dot;
  y.w_B = x.w_B + h * d.w_dot;
  return y;
}

/// Vee of the skew-symmetric part: \f$ (M - M^T)^\vee / 2 \f$.
Eigen::Vector3d SkewVee(const Eigen::Matrix3d& M) {
  return 0.5 * Eigen::Vector3d(M(2, 1) - M(1, 2), M(0, 2) - M(2, 0), M(1, 0) - M(0, 1));
}

/// Rotation with thrust axis `z_W` (unit) and yaw `yaw`: x_B lies in the plane of
/// z_W and the heading [cos ψ, sin ψ, 0].
Eigen::Matrix3d AttitudeFromThrustAndYaw(const Eigen::Vector3d& z_W, double yaw) {
  const Eigen::Vector3d x_c(std::cos(yaw), std::sin(yaw), 0.0);
  const Eigen::Vector3d y_W = z_W.cross(x_c).normalized();
  const Eigen::Vector3d x_W = y_W.cross(z_W);
  Eigen::Matrix3d R;
  R.col(0) = x_W;
  R.col(1) = y_W;
  R.col(2) = z_W;
  return R;
}

/// Attitude, thrust and body rates of the drag-free flat flight at one instant.
AttitudeReference FlatAttitudeAndRates(const FlatOutput& f) {
  AttitudeReference a;
  const Eigen::Vector3d t_W = f.a_W - kGravityW;
  a.thrust = t_W.norm();
  const Eigen::Vector3d z_W = t_W / a.thrust;
  a.R_W_B = AttitudeFromThrustAndYaw(z_W, f.yaw);
  const Eigen::Vector3d h = (f.j_W - z_W.dot(f.j_W) * z_W) / a.thrust;
  a.w_B = Eigen::Vector3d(-h.dot(a.R_W_B.col(1)), h.dot(a.R_W_B.col(0)), f.yaw_rate * z_W.z());
  return a;
}

}  // namespace

Eigen::Vector3d DragB(double k1, const Eigen::Vector3d& v_B) {
  return Eigen::Vector3d(-k1 * v_B.x(), -k1 * v_B.y(), 0.0);
}

Eigen::Vector3d SpecificForceB(const RigidBodyState& x, const ControlInput& u, double k1) {
  const Eigen::Vector3d v_B = x.q_W_B.conjugate() * x.v_W;
  return u.thrust * kE3 + DragB(k1, v_B);
}

Eigen::Vector3d AccelerationW(const RigidBodyState& x, const ControlInput& u, double k1) {
  return x.q_W_B * SpecificForceB(x, u, k1) + kGravityW;
}

RigidBodyState Rk4Step(const RigidBodyState& x, const ControlInput& u, double k1, double dt_s) {
  const Derivative k_1 = Evaluate(x, u, k1);
  const Derivative k_2 = Evaluate(Advance(x, k_1, 0.5 * dt_s), u, k1);
  const Derivative k_3 = Evaluate(Advance(x, k_2, 0.5 * dt_s), u, k1);
  const Derivative k_4 = Evaluate(Advance(x, k_3, dt_s), u, k1);
  Derivative sum;
  sum.p_dot = k_1.p_dot + 2.0 * k_2.p_dot + 2.0 * k_3.p_dot + k_4.p_dot;
  sum.v_dot = k_1.v_dot + 2.0 * k_2.v_dot + 2.0 * k_3.v_dot + k_4.v_dot;
  sum.q_dot = k_1.q_dot + 2.0 * k_2.q_dot + 2.0 * k_3.q_dot + k_4.q_dot;
  sum.w_dot = k_1.w_dot + 2.0 * k_2.w_dot + 2.0 * k_3.w_dot + k_4.w_dot;
  RigidBodyState y = Advance(x, sum, dt_s / 6.0);
  y.q_W_B.normalize();
  return y;
}

AttitudeReference FlatAttitude(const Reference& ref, double t_s) {
  constexpr double kHalfStep = 5e-4;  // s; central difference for the angular acceleration
  AttitudeReference a = FlatAttitudeAndRates(ref.Evaluate(t_s));
  const Eigen::Vector3d w_plus = FlatAttitudeAndRates(ref.Evaluate(t_s + kHalfStep)).w_B;
  const Eigen::Vector3d w_minus = FlatAttitudeAndRates(ref.Evaluate(t_s - kHalfStep)).w_B;
  a.alpha_B = (w_plus - w_minus) / (2.0 * kHalfStep);
  return a;
}

GeometricController::GeometricController(const Reference& ref, double k1, const ControllerGains& gains)
    : ref_(ref), k1_(k1), gains_(gains) {}

ControlInput GeometricController::Compute(const RigidBodyState& x, double t_s) const {
  const FlatOutput f = ref_.Evaluate(t_s);
  const Eigen::Matrix3d R = x.q_W_B.toRotationMatrix();

  // Position loop: wanted acceleration, minus gravity and the drag the vehicle feels now.
  const double kp = gains_.position_omega * gains_.position_omega;
  const double kd = 2.0 * gains_.position_zeta * gains_.position_omega;
  const Eigen::Vector3d drag_W = R * DragB(k1_, R.transpose() * x.v_W);
  const Eigen::Vector3d t_W = f.a_W + kp * (f.p_W - x.p_W_B) + kd * (f.v_W - x.v_W) - kGravityW - drag_W;

  ControlInput u;
  u.thrust = std::clamp(t_W.dot(R.col(2)), gains_.min_thrust, gains_.max_thrust);

  // Attitude loop around the flat attitude, re-aimed along the commanded thrust axis.
  const AttitudeReference flat = FlatAttitude(ref_, t_s);
  const Eigen::Matrix3d R_d = AttitudeFromThrustAndYaw(t_W.normalized(), f.yaw);
  const double k_R = gains_.attitude_omega * gains_.attitude_omega;
  const double k_w = 2.0 * gains_.attitude_zeta * gains_.attitude_omega;
  const Eigen::Matrix3d R_B_D = R.transpose() * R_d;
  const Eigen::Vector3d e_R = SkewVee(R_B_D.transpose());  // ½ (R_dᵀR − RᵀR_d)^∨
  const Eigen::Vector3d e_w = x.w_B - R_B_D * flat.w_B;
  u.alpha_B = -k_R * e_R - k_w * e_w + R_B_D * flat.alpha_B;
  return u;
}

RigidBodyState StateOnReference(const Reference& ref, double t_s) {
  const FlatOutput f = ref.Evaluate(t_s);
  const AttitudeReference a = FlatAttitude(ref, t_s);
  RigidBodyState x;
  x.p_W_B = f.p_W;
  x.v_W = f.v_W;
  x.q_W_B = Eigen::Quaterniond(a.R_W_B).normalized();
  x.w_B = a.w_B;
  return x;
}

}  // namespace vif::sim
