#pragma once
// Random states and inputs for the model Jacobian tests.
#include <random>

#include "vif/core/state.h"

namespace vif::test {

inline State RandomState(std::mt19937& rng) {
  std::normal_distribution<double> n(0, 1);
  State x;
  x.p_W_B = {n(rng), n(rng), 1.5 + 0.3 * n(rng)};
  x.v_B = {n(rng), n(rng), 0.5 * n(rng)};
  x.q_W_B = Eigen::Quaterniond(3 + n(rng), 0.5 * n(rng), 0.5 * n(rng), n(rng)).normalized();
  x.w_B = 0.8 * Eigen::Vector3d(n(rng), n(rng), n(rng));
  x.b_g = 0.01 * Eigen::Vector3d(n(rng), n(rng), n(rng));
  x.b_a = 0.1 * Eigen::Vector3d(n(rng), n(rng), n(rng));
  return x;
}

}  // namespace vif::test
