#include "vif/core/process_model.h"

#include "vif/core/config.h"

namespace vif {

ProcessModelParams::ProcessModelParams(const ModelConfig& model, const ImuConfig& imu)
    : kind(model.kind),
      k1(model.k1),
      gravity(model.gravity),
      drag_accel_density(model.drag_accel_density),
      accel_noise_density(imu.accel_noise_density),
      angular_accel_density(model.angular_accel_density),
      gyro_noise_density(imu.gyro_noise_density),
      gyro_random_walk(imu.gyro_random_walk),
      accel_random_walk(imu.accel_random_walk),
      position_integration_density(model.position_integration_density),
      attitude_integration_density(model.attitude_integration_density),
      constvel_accel_density(model.constvel_accel_density) {}

ProcessModelParams ProcessModelParams::FromConfig(const Config& c) { return ProcessModelParams(c.model, c.imu); }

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

ProcessJacobian ProcessNoiseCovariance(const ProcessModelParams& m, double dt, const ProcessJacobian& G) {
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
