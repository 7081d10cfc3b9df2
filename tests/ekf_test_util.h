#pragma once
// Shared fixtures of the EKF tests: a simulated flight, run helpers and error
// metrics against the simulator's ground truth.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <functional>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "support/test_support.h"
#include "vif/core/chi2.h"
#include "vif/core/config.h"
#include "vif/ekf/ekf.h"
#include "vif/pipeline/runner.h"
#include "vif/sim/simulator.h"

namespace vif::test {

inline Config SimConfig(double duration_s, uint64_t seed) {
  Config c = LoadConfig(SourceDir() / "config" / "ardrone_sim.yaml");
  c.sim.duration_s = duration_s;
  c.sim.seed = seed;
  return c;
}

inline sim::Simulation SimulateFlight(double duration_s, uint64_t seed) {
  return sim::Simulate(SimConfig(duration_s, seed));
}

inline RunResult RunEkf(const sim::Simulation& s, const Config& c, bool vision = true,
                        bool from_gt = true) {
  EkfOptions o;
  o.vision = vision;
  Ekf ekf(c, o);
  RunOptions ro;
  ro.init_from_ground_truth = from_gt;
  return RunEstimator(ekf, s.log, c, ro);
}

/// The true vehicle state at t (ω from the state itself is not in the ground truth).
inline State TrueState(const FlightLog& log, const Config& c, int64_t t_ns) {
  const auto g = sim::InterpolateGroundTruth(log.ground_truth, t_ns);
  EXPECT_TRUE(g.has_value());
  const Eigen::Quaterniond q_B_I = c.imu.q_B_I.normalized();
  State x;
  x.p_W_B = g->p_W_I;
  x.q_W_B = (g->q_W_I * q_B_I.conjugate()).normalized();
  x.v_B = x.q_W_B.conjugate() * g->v_W;
  x.b_g = q_B_I * g->b_g;
  x.b_a = q_B_I * g->b_a;
  return x;
}

struct Errors {
  Eigen::Vector3d rms_p = Eigen::Vector3d::Zero();  ///< per axis (m)
  double rms_v = 0;                                 ///< |v_B error| RMS (m/s)
  double max_roll_pitch_deg = 0;
  bool finite = true;
};

inline Errors ComputeErrors(const RunResult& r, const FlightLog& log, const Config& c,
                            double skip_s = 0.0) {
  Errors e;
  int n = 0;
  const int64_t t0 = r.frames.empty() ? 0 : r.frames.front().t_ns;
  for (const auto& f : r.frames) {
    if ((f.t_ns - t0) * 1e-9 < skip_s) continue;
    const State x = TrueState(log, c, f.t_ns);
    e.finite = e.finite && f.x.ToAmbient().allFinite() && f.P.allFinite();
    e.rms_p += (f.x.p_W_B - x.p_W_B).cwiseAbs2();
    e.rms_v += (f.x.q_W_B * f.x.v_B - x.q_W_B * x.v_B).squaredNorm();
    // Tilt error: angle between the estimated and true body z axes in W.
    const Eigen::Vector3d z_est = f.x.q_W_B * Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d z_true = x.q_W_B * Eigen::Vector3d::UnitZ();
    const double tilt = std::acos(std::clamp(z_est.dot(z_true), -1.0, 1.0)) * 180.0 / M_PI;
    e.max_roll_pitch_deg = std::max(e.max_roll_pitch_deg, tilt);
    ++n;
  }
  if (n > 0) {
    e.rms_p = (e.rms_p / n).cwiseSqrt();
    e.rms_v = std::sqrt(e.rms_v / n);
  }
  return e;
}

/// Mean NEES over seeded Monte-Carlo runs of a flight, over the frames after `skip_s`.
struct MonteCarloNees {
  double position = 0, attitude = 0;
  double pose = 0;     ///< 6 dof: position and attitude with their cross covariance
  double vehicle = 0;  ///< 15 dof: the state without ω (not in the ground truth)
  Eigen::Matrix<double, 6, 1> block = Eigen::Matrix<double, 6, 1>::Zero();  ///< p v θ ω bg ba (ω: 0)
  int runs = 0;
  /// The 95% band of the mean of `runs` NEES values of d dof: χ²(runs·d)/runs at 0.025, 0.975.
  std::pair<double, double> Band(int d) const {
    return {Chi2Quantile(0.025, runs * d) / runs, Chi2Quantile(0.975, runs * d) / runs};
  }
  /// The figures and their bands, for the test log.
  std::string Report(const std::string& who) const {
    std::ostringstream s;
    s << who << " mean NEES per 3-dof block p v θ (ω: not in the truth) bg ba: " << block.transpose() << "\n"
      << who << " mean NEES: position " << position << " attitude " << attitude << " (3-dof band " << Band(3).first
      << " .. " << Band(3).second << "), vehicle " << vehicle << " (15-dof band " << Band(15).first << " .. "
      << Band(15).second << "), pose " << pose << " (6-dof band " << Band(6).first << " .. " << Band(6).second
      << ")\n";
    return s.str();
  }
};

/// Which of a run's outputs the NEES is taken of: its frames (for a smoother, the fixed-lag
/// output) or, for a smoother, the newest-state estimates as they were made.
enum class NeesOutput { kFrames, kOnline };

/// A proper Monte-Carlo run per seed: the true biases and the initial estimate's error are
/// both draws from the estimator's prior; `make` builds the estimator for a run's config.
inline MonteCarloNees MeanNeesOverSeeds(int runs, double duration_s, double skip_s,
                                        const std::function<std::unique_ptr<Estimator>(const Config&)>& make,
                                        NeesOutput output = NeesOutput::kFrames) {
  MonteCarloNees m;
  m.runs = runs;
  int n = 0;
  for (int seed = 1; seed <= runs; ++seed) {
    Config sc = SimConfig(duration_s, 100 + seed);
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> n01(0, 1);
    for (int k = 0; k < 3; ++k) {
      sc.sim.initial_gyro_bias[k] = sc.init.sigma_bg * n01(rng);
      sc.sim.initial_accel_bias[k] = sc.init.sigma_ba * n01(rng);
    }
    const sim::Simulation s = sim::Simulate(sc);
    StateEstimate init = InitialEstimate(s.log, s.config, true);
    const Eigen::LLT<TangentMatrix> L(init.P);
    TangentVector<double> draw;
    for (int k = 0; k < 18; ++k) draw[k] = n01(rng);
    init.x = init.x.Plus((L.matrixL() * draw).eval());
    const std::unique_ptr<Estimator> estimator = make(s.config);
    RunOptions ro;
    ro.initial = init;
    const RunResult r = RunEstimator(*estimator, s.log, s.config, ro);
    const std::vector<StateEstimate>& out = output == NeesOutput::kOnline ? r.online : r.frames;
    const int64_t t0 = out.front().t_ns;
    for (const auto& f : out) {
      if ((f.t_ns - t0) * 1e-9 < skip_s) continue;
      const State x = TrueState(s.log, s.config, f.t_ns);
      const TangentVector<double> e = x.Minus(f.x);
      std::vector<int> idx;
      for (int k = 0; k < 18; ++k)
        if (k < Tangent::kW || k >= Tangent::kW + 3) idx.push_back(k);
      Eigen::VectorXd e15(15);
      Eigen::MatrixXd P15(15, 15);
      for (int a = 0; a < 15; ++a) {
        e15[a] = e[idx[a]];
        for (int b = 0; b < 15; ++b) P15(a, b) = f.P(idx[a], idx[b]);
      }
      m.position += e.segment<3>(0).dot(f.P.block<3, 3>(0, 0).ldlt().solve(e.segment<3>(0).eval()));
      m.attitude += e.segment<3>(6).dot(f.P.block<3, 3>(6, 6).ldlt().solve(e.segment<3>(6).eval()));
      m.vehicle += e15.dot(P15.ldlt().solve(e15));
      Eigen::Matrix<double, 6, 1> e6;
      e6 << e.segment<3>(Tangent::kP), e.segment<3>(Tangent::kTheta);
      Eigen::Matrix<double, 6, 6> P6;
      P6 << f.P.block<3, 3>(Tangent::kP, Tangent::kP), f.P.block<3, 3>(Tangent::kP, Tangent::kTheta),
          f.P.block<3, 3>(Tangent::kTheta, Tangent::kP), f.P.block<3, 3>(Tangent::kTheta, Tangent::kTheta);
      m.pose += e6.dot(P6.ldlt().solve(e6));
      for (int b = 0; b < 6; ++b) {
        if (b == 3) continue;
        const Eigen::Vector3d eb = e.segment<3>(3 * b);
        m.block[b] += eb.dot(f.P.block<3, 3>(3 * b, 3 * b).ldlt().solve(eb));
      }
      ++n;
    }
  }
  m.position /= n;
  m.attitude /= n;
  m.vehicle /= n;
  m.pose /= n;
  m.block /= n;
  return m;
}

}  // namespace vif::test
