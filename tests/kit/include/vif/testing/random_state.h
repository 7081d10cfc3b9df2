#pragma once
/// \file
/// Seeded random states and tangent steps for Jacobian and round-trip tests.

#include <random>

#include "vif/core/state.h"

namespace vif::testing {

/// A state away from the identity in every block, as a hovering quadrotor could be:
/// position about 1.5 m up, speeds of about 1 m/s, any attitude near level, ω ~0.8 rad/s,
/// small biases.
State RandomState(std::mt19937& rng);

/// A tangent step with independent N(0, scale²) entries.
TangentVector<double> RandomTangent(std::mt19937& rng, double scale);

}  // namespace vif::testing
