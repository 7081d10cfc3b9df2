#include "vif/testing/nees.h"

#include <Eigen/Cholesky>
#include <random>
#include <sstream>
#include <vector>

#include "vif/core/chi2.h"
#include "vif/pipeline/runner.h"

namespace vif::testing {

double Nees(const Eigen::VectorXd& e, const Eigen::MatrixXd& P) { return e.dot(P.ldlt().solve(e)); }

std::pair<double, double> Chi2MeanBand(int dof, int runs, double probability) {
  const double tail = (1 - probability) / 2;
  return {Chi2Quantile(tail, runs * dof) / runs, Chi2Quantile(1 - tail, runs * dof) / runs};
}

std::string MonteCarloNees::Report(const std::string& who) const {
  std::ostringstream s;
  s << who << " mean NEES per 3-dof block p v θ (ω: not in the truth) bg ba: " << block.transpose() << "\n"
    << who << " mean NEES: position " << position << " attitude " << attitude << " (3-dof band " << Band(3).first
    << " .. " << Band(3).second << "), vehicle " << vehicle << " (15-dof band " << Band(15).first << " .. "
    << Band(15).second << "), pose " << pose << " (6-dof band " << Band(6).first << " .. " << Band(6).second << ")\n";
  return s.str();
}

namespace {

/// The indices first … first + n − 1.
std::vector<int> Range(int first, int n) {
  std::vector<int> idx(n);
  for (int k = 0; k < n; ++k) idx[k] = first + k;
  return idx;
}

/// NEES of the error's entries `idx` with their block of P.
double NeesOf(const TangentVector<double>& e, const TangentMatrix& P, const std::vector<int>& idx) {
  const int d = static_cast<int>(idx.size());
  Eigen::VectorXd e_sub(d);
  Eigen::MatrixXd P_sub(d, d);
  for (int a = 0; a < d; ++a) {
    e_sub[a] = e[idx[a]];
    for (int b = 0; b < d; ++b) P_sub(a, b) = P(idx[a], idx[b]);
  }
  return Nees(e_sub, P_sub);
}

}  // namespace

MonteCarloNees MeanNeesOverSeeds(int runs, const FlightFixture& flight, double skip_s,
                                 const std::function<std::unique_ptr<Estimator>(const Config&)>& make,
                                 NeesOutput output) {
  const std::vector<int> position_idx = Range(Tangent::kP, 3), attitude_idx = Range(Tangent::kTheta, 3);
  std::vector<int> pose_idx = position_idx, vehicle_idx;  // vehicle: every entry but ω (not in the truth)
  pose_idx.insert(pose_idx.end(), attitude_idx.begin(), attitude_idx.end());
  for (int k = 0; k < Tangent::kDim; ++k)
    if (k < Tangent::kW || k >= Tangent::kW + 3) vehicle_idx.push_back(k);
  MonteCarloNees m;
  m.runs = runs;
  int n = 0;
  for (int seed = 1; seed <= runs; ++seed) {
    FlightFixture f = flight;
    f.seed = 100 + seed;
    Config sc = FixtureConfig(f);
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
    for (int k = 0; k < Tangent::kDim; ++k) draw[k] = n01(rng);
    init.x = init.x.Plus((L.matrixL() * draw).eval());
    const std::unique_ptr<Estimator> estimator = make(s.config);
    RunOptions ro;
    ro.initial = init;
    const RunResult r = RunEstimator(*estimator, s.log, s.config, ro);
    const std::vector<StateEstimate>& out = output == NeesOutput::kOnline ? r.online : r.frames;
    const int64_t t0 = out.front().t_ns;
    for (const auto& est : out) {
      if ((est.t_ns - t0) * 1e-9 < skip_s) continue;
      const State x = TrueState(s.log, s.config, est.t_ns);
      const TangentVector<double> e = x.Minus(est.x);
      m.position += NeesOf(e, est.P, position_idx);
      m.attitude += NeesOf(e, est.P, attitude_idx);
      m.vehicle += NeesOf(e, est.P, vehicle_idx);
      m.pose += NeesOf(e, est.P, pose_idx);
      for (int b = 0; b < 6; ++b) {
        if (b == 3) continue;
        m.block[b] += NeesOf(e, est.P, Range(3 * b, 3));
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

}  // namespace vif::testing
