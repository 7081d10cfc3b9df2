#include "vif/testing/random_state.h"

namespace vif::testing {

State RandomState(std::mt19937& rng) {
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

TangentVector<double> RandomTangent(std::mt19937& rng, double scale) {
  std::normal_distribution<double> n(0, scale);
  TangentVector<double> d;
  for (int k = 0; k < Tangent::kDim; ++k) d[k] = n(rng);
  return d;
}

}  // namespace vif::testing
