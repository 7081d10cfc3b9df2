#include "vif/testing/flight_fixture.h"

#include <stdexcept>

namespace vif::testing {

Config FixtureConfig(const FlightFixture& fixture) {
  const std::filesystem::path rig(fixture.rig);
  Config c = LoadConfig(rig.has_parent_path() ? rig : ShippedConfigDir() / rig);
  c.sim.duration_s = fixture.duration_s;
  c.sim.seed = fixture.seed;
  return c;
}

sim::Simulation SimulateFixture(const FlightFixture& fixture) { return sim::Simulate(FixtureConfig(fixture)); }

State TrueState(const FlightLog& log, const Config& config, int64_t t_ns) {
  const auto g = sim::InterpolateGroundTruth(log.ground_truth, t_ns);
  if (!g) throw std::out_of_range("TrueState: stamp " + std::to_string(t_ns) + " ns is outside the ground truth");
  const Eigen::Quaterniond q_B_I = config.imu.q_B_I.normalized();
  State x;
  x.p_W_B = g->p_W_I;
  x.q_W_B = (g->q_W_I * q_B_I.conjugate()).normalized();
  x.v_B = x.q_W_B.conjugate() * g->v_W;
  x.b_g = q_B_I * g->b_g;
  x.b_a = q_B_I * g->b_a;
  return x;
}

}  // namespace vif::testing
