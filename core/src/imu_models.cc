#include "vif/core/imu_models.h"

namespace vif {

ImuReadingPrediction PredictImuReading(const VehicleState<double>& x, const Eigen::Matrix<double, 18, 18>& P,
                                       const Vec3<double>& w_B, const Eigen::Vector2d& a_xy_B, double k1,
                                       double gyro_sigma, double accel_xy_sigma) {
  ImuReadingPrediction p;
  Eigen::Matrix<double, 3, 18> H_g;
  Eigen::Matrix<double, 2, 18> H_a;
  p.nu.head<3>() = w_B - GyroMeasurement<double>(x, &H_g);
  p.nu.tail<2>() = a_xy_B - AccelDragMeasurement<double>(x, k1, &H_a);
  p.H << H_g, H_a;
  p.PHt = P * p.H.transpose();
  p.S = p.H * p.PHt;
  p.S.diagonal() += (Eigen::Matrix<double, 5, 1>() << Eigen::Vector3d::Constant(gyro_sigma * gyro_sigma),
                     Eigen::Vector2d::Constant(accel_xy_sigma * accel_xy_sigma))
                        .finished();
  return p;
}

}  // namespace vif
