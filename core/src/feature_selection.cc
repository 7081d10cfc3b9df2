#include "vif/core/feature_selection.h"

#include <algorithm>
#include <limits>

namespace vif {

std::vector<size_t> SpreadNewFeatures(const std::vector<FeatureObservation>& obs, const std::vector<bool>& tracked,
                                      const std::vector<bool>& candidate) {
  std::vector<double> d2(obs.size(), std::numeric_limits<double>::infinity());
  const auto take = [&](size_t j) {
    for (size_t k = 0; k < obs.size(); ++k) d2[k] = std::min(d2[k], (obs[k].uv - obs[j].uv).squaredNorm());
  };
  for (size_t i = 0; i < obs.size(); ++i)
    if (tracked[i]) take(i);
  std::vector<bool> open = candidate;
  std::vector<size_t> order;
  while (true) {
    size_t best = obs.size();
    for (size_t k = 0; k < obs.size(); ++k)
      if (open[k] && (best == obs.size() || d2[k] > d2[best])) best = k;
    if (best == obs.size()) break;
    order.push_back(best);
    open[best] = false;
    take(best);
  }
  return order;
}

}  // namespace vif
