// What a downstream suite does with the installed testing kit, vif::testing: it writes a
// factor of its own and checks its Jacobians (and that the check catches a wrong one),
// and runs the EKF on a fixture flight and asserts its NEES in the χ² band.
#include <ceres/sized_cost_function.h>
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <memory>
#include <random>

#include "vif/core/state.h"
#include "vif/ekf/ekf.h"
#include "vif/testing/factor_testing.h"
#include "vif/testing/flight_fixture.h"
#include "vif/testing/nees.h"
#include "vif/testing/random_state.h"

namespace {

/// A barometer-like height reading of the body origin, r = (p_W_B.z − z) / σ, on a vif
/// State block (ambient 19). `wrong_sign` flips its Jacobian, as a bug would.
class HeightFactor : public ceres::SizedCostFunction<1, vif::Ambient::kDim> {
 public:
  HeightFactor(double z_m, double sigma_m, bool wrong_sign = false)
      : z_m_(z_m), sigma_m_(sigma_m), sign_(wrong_sign ? -1.0 : 1.0) {}

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    residuals[0] = (parameters[0][vif::Ambient::kP + 2] - z_m_) / sigma_m_;
    if (jacobians && jacobians[0]) {
      Eigen::Map<Eigen::Matrix<double, 1, vif::Ambient::kDim>> J(jacobians[0]);
      J.setZero();
      J[vif::Ambient::kP + 2] = sign_ / sigma_m_;
    }
    return true;
  }

 private:
  double z_m_, sigma_m_, sign_;
};

TEST(DownstreamKit, ANewFactorsJacobiansPassTheCheck) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 5; ++trial) {
    vif::testing::FactorBlocks b;
    b.AddState(vif::testing::RandomState(rng));
    const HeightFactor f(1.2, 0.05);
    EXPECT_FACTOR_JACOBIANS("HeightFactor", f, b, 1e-7, 1e-6);
  }
}

TEST(DownstreamKit, TheCheckCatchesAWrongJacobian) {
  std::mt19937 rng(4);
  vif::testing::FactorBlocks b;
  b.AddState(vif::testing::RandomState(rng));
  const HeightFactor bad(1.2, 0.05, /*wrong_sign=*/true);
  const vif::testing::FactorJacobianCheck c = vif::testing::CheckFactorJacobians(bad, b, 1e-7, 1e-6);
  EXPECT_FALSE(c.ok) << c.Summary();
  EXPECT_GT(c.central_difference_error, 1.0);
}

TEST(DownstreamKit, EkfNeesOverSeededRunsLiesInTheChiSquareBand) {
  const vif::testing::MonteCarloNees m = vif::testing::MeanNeesOverSeeds(
      20, {"ardrone_sim.yaml", 15.0, 1}, 2.0, [](const vif::Config& c) { return std::make_unique<vif::Ekf>(c); });
  std::cout << m.Report("EKF");
  EXPECT_GT(m.position, m.Band(3).first);
  EXPECT_LT(m.position, m.Band(3).second);
  EXPECT_GT(m.attitude, m.Band(3).first);
  EXPECT_LT(m.attitude, m.Band(3).second);
}

TEST(DownstreamKit, TheTrueStateOfAFixtureFlight) {
  const vif::sim::Simulation s = vif::testing::SimulateFixture({"ardrone_sim.yaml", 3.0, 2});
  const vif::GroundTruthState& g = s.log.ground_truth[s.log.ground_truth.size() / 2];
  const int64_t t_ns = g.t_ns;
  const vif::State x = vif::testing::TrueState(s.log, s.config, t_ns);
  EXPECT_TRUE(x.ToAmbient().allFinite());
  EXPECT_LT((x.p_W_B - g.p_W_I).norm(), 1e-12);  // the rig's IMU is at the body origin
  EXPECT_LT((x.q_W_B * x.v_B - g.v_W).norm(), 1e-12);
  EXPECT_THROW(vif::testing::TrueState(s.log, s.config, t_ns + 3'000'000'000LL), std::out_of_range);
}

}  // namespace
