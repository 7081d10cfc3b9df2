#include "vif/core/process_model.h"

namespace vif {

ProcessModelParams ProcessModelParams::FromConfig(const Config& c) {
  ProcessModelParams m;
  m.kind = c.model.kind;
  m.k1 = c.model.k1;
  m.gravity = c.model.gravity;
  m.drag_accel_density = c.model.drag_accel_density;
  m.accel_noise_density = c.imu.accel_noise_density;
  m.angular_accel_density = c.model.angular_accel_density;
  m.gyro_noise_density = c.imu.gyro_noise_density;
  m.gyro_random_walk = c.imu.gyro_random_walk;
  m.accel_random_walk = c.imu.accel_random_walk;
  m.position_integration_density = c.model.position_integration_density;
  m.attitude_integration_density = c.model.attitude_integration_density;
  m.constvel_accel_density = c.model.constvel_accel_density;
  return m;
}

Eigen::Matrix<double, 18, 1> ProcessNoiseVariances(const ProcessModelParams& m, double dt) {
  using N = ProcessNoiseIndex;
  Eigen::Matrix<double, 18, 1> s;
  const auto sq = [](double x) { return x * x; };
  switch (m.kind) {
    case ProcessModelKind::kDrag:
      s.segment<3>(N::kA) << sq(m.drag_accel_density) / dt, sq(m.drag_accel_density) / dt,
          sq(m.accel_noise_density) / dt;
      s.segment<3>(N::kW).setConstant(sq(m.angular_accel_density) * dt);
      break;
    case ProcessModelKind::kStrapdown:
      s.segment<3>(N::kA).setConstant(sq(m.accel_noise_density) / dt);
      s.segment<3>(N::kW).setConstant(sq(m.gyro_noise_density) / dt);
      break;
    case ProcessModelKind::kConstVel:
      s.segment<3>(N::kA).setConstant(sq(m.constvel_accel_density) / dt);
      s.segment<3>(N::kW).setConstant(sq(m.angular_accel_density) * dt);
      break;
  }
  s.segment<3>(N::kP).setConstant(sq(m.position_integration_density) * dt);
  s.segment<3>(N::kTheta).setConstant(sq(m.attitude_integration_density) * dt);
  s.segment<3>(N::kBg).setConstant(sq(m.gyro_random_walk) * dt);
  s.segment<3>(N::kBa).setConstant(sq(m.accel_random_walk) * dt);
  return s;
}

ProcessJacobian ProcessNoiseCovariance(const ProcessModelParams& m, double dt,
                                       const ProcessJacobian& G) {
  const Eigen::Matrix<double, 18, 1> var = ProcessNoiseVariances(m, dt);
  ProcessJacobian Q = G * var.asDiagonal() * G.transpose();
  return 0.5 * (Q + Q.transpose());
}

ProcessJacobian PredictStateAndCovariance(const ProcessModelParams& m, VehicleState<double>* x,
                                          Eigen::Matrix<double, Tangent::kDim, Tangent::kDim>* P,
                                          const BodyImu<double>& u, double dt) {
  ProcessJacobian F, G;
  *x = PropagateState<double>(m, *x, u, dt, &F, &G);
  const ProcessJacobian P_new = F * *P * F.transpose() + ProcessNoiseCovariance(m, dt, G);
  *P = 0.5 * (P_new + P_new.transpose());
  return F;
}

}  // namespace vif
