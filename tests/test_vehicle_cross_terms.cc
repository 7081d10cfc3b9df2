// The deferred vehicle-feature cross terms (core/vehicle_cross_terms.h) against the dense
// sequence of Kalman steps on the joint covariance they stand for.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <random>

#include "vif/core/vehicle_cross_terms.h"

namespace vif {
namespace {

Eigen::MatrixXd RandomSpd(int n, std::mt19937_64* rng) {
  std::normal_distribution<double> n01(0, 1);
  Eigen::MatrixXd A(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) A(i, j) = n01(*rng);
  return 0.1 * A * A.transpose() / n + 0.01 * Eigen::MatrixXd::Identity(n, n);
}

template <int Rows, int Cols>
Eigen::Matrix<double, Rows, Cols> RandomMatrix(std::mt19937_64* rng, double scale) {
  std::normal_distribution<double> n01(0, 1);
  Eigen::Matrix<double, Rows, Cols> M;
  for (int i = 0; i < Rows; ++i)
    for (int j = 0; j < Cols; ++j) M(i, j) = scale * n01(*rng);
  return M;
}

TEST(VehicleCrossTerms, MatchTheDenseJointKalmanSequence) {
  std::mt19937_64 rng(7);
  const int nf = 9;  // an inverse-depth and a Euclidean feature
  const int n = 18 + nf;
  Eigen::MatrixXd P = RandomSpd(n, &rng);  // dense reference
  Eigen::VectorXd y_f = Eigen::VectorXd::Zero(nf);
  Eigen::MatrixXd P_def = P;  // deferred
  TangentMatrix P_vv = P_def.topLeftCorner<18, 18>();
  State x;
  VehicleCrossTerms cross;
  for (int step = 0; step < 6; ++step) {
    // Propagation: δx ← F δx, Q on the vehicle.
    const TangentMatrix F = TangentMatrix::Identity() + RandomMatrix<18, 18>(&rng, 0.05);
    const TangentMatrix Q = RandomSpd(18, &rng) * 0.1;
    P.topLeftCorner(18, 18) = F * P.topLeftCorner(18, 18) * F.transpose() + Q;
    P.topRightCorner(18, nf) = F * P.topRightCorner(18, nf);
    P.bottomLeftCorner(nf, 18) = P.topRightCorner(18, nf).transpose();
    P_vv = F * P_vv * F.transpose() + Q;
    cross.Propagate(F);
    if (step % 2 == 1) continue;
    // A 5-row vehicle measurement.
    const Eigen::Matrix<double, 5, 18> H = RandomMatrix<5, 18>(&rng, 1.0);
    const Eigen::Matrix<double, 5, 1> nu = RandomMatrix<5, 1>(&rng, 0.1);
    Eigen::Matrix<double, 5, 5> S = H * P_vv * H.transpose();
    S.diagonal().array() += 0.05;
    const Eigen::LLT<Eigen::Matrix<double, 5, 5>> llt(S);
    const Eigen::Matrix<double, 18, 5> PHt = P_vv * H.transpose();
    State x_def = x;
    const VehicleUpdate<5> u = UpdateVehicleState<5>(&x_def, &P_vv, nu, PHt, llt);
    cross.Update<5>(H, nu, llt, u);
    // Dense: K over the whole joint state, then the rotation reset Γ on the vehicle rows.
    const Eigen::MatrixXd PHt_joint = P.leftCols(18) * H.transpose();
    const Eigen::MatrixXd K = PHt_joint * S.inverse();
    y_f += K.bottomRows(nf) * nu;
    P -= K * H * P.topRows(18);
    P.middleRows(Tangent::kTheta, 3) = u.Gamma * P.middleRows(Tangent::kTheta, 3);
    P.middleCols(Tangent::kTheta, 3) = P.middleCols(Tangent::kTheta, 3) * u.Gamma.transpose();
    P = 0.5 * (P + P.transpose()).eval();
    x = x_def;
  }
  ASSERT_TRUE(cross.pending());
  Eigen::VectorXd dy;
  cross.Flush(P_def.topRightCorner(18, nf), P_def.bottomRightCorner(nf, nf), &dy);
  EXPECT_FALSE(cross.pending());
  const double scale = P.cwiseAbs().maxCoeff();
  EXPECT_LT((P_vv - P.topLeftCorner(18, 18)).cwiseAbs().maxCoeff(), 1e-12 * scale);
  EXPECT_LT((P_def.topRightCorner(18, nf) - P.topRightCorner(18, nf)).cwiseAbs().maxCoeff(), 1e-12 * scale);
  EXPECT_LT((P_def.bottomRightCorner(nf, nf) - P.bottomRightCorner(nf, nf)).cwiseAbs().maxCoeff(), 1e-12 * scale);
  EXPECT_LT((dy - y_f).cwiseAbs().maxCoeff(), 1e-12);
}

}  // namespace
}  // namespace vif
