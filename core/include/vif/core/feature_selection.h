#pragma once
/// \file
/// Which new features an estimator takes from an image, shared by the EKF and the
/// smoother so both make the same choice.

#include <cstddef>
#include <vector>

#include "vif/io/log_types.h"

namespace vif {

/// Orders the candidate observations `obs[i]` with `candidate[i]` true for use as new
/// features: greedily, each next one the farthest (in pixels) from the tracked ones
/// (`tracked[i]`) and from those already chosen, so new features spread over the image.
/// Ties go to the lower index; deterministic.
std::vector<size_t> SpreadNewFeatures(const std::vector<FeatureObservation>& obs, const std::vector<bool>& tracked,
                                      const std::vector<bool>& candidate);

}  // namespace vif
