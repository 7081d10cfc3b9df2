#include "vif/eval/association.h"

#include <algorithm>
#include <cmath>
#include <tuple>
#include "vif/core/error.h"

namespace vif::eval {
namespace {

/// Index of the stamp in `sorted` nearest to `t` (the earlier one on a tie).
size_t NearestIndex(const std::vector<double>& sorted, double t) {
  const size_t j = static_cast<size_t>(std::lower_bound(sorted.begin(), sorted.end(), t) - sorted.begin());
  if (j == 0) return 0;
  if (j == sorted.size()) return j - 1;
  return std::abs(sorted[j - 1] - t) <= std::abs(sorted[j] - t) ? j - 1 : j;
}

std::vector<PosePair> AssociateNearest(const std::vector<double>& t_gt, const std::vector<double>& t_est,
                                       double max_dt) {
  std::vector<PosePair> pairs;
  const bool est_is_short = t_est.size() <= t_gt.size();
  const std::vector<double>& t_short = est_is_short ? t_est : t_gt;
  const std::vector<double>& t_long = est_is_short ? t_gt : t_est;
  for (size_t i = 0; i < t_short.size(); ++i) {
    const size_t j = NearestIndex(t_long, t_short[i]);
    if (!(std::abs(t_long[j] - t_short[i]) <= max_dt)) continue;
    pairs.push_back(est_is_short ? PosePair{j, i} : PosePair{i, j});
  }
  return pairs;
}

std::vector<PosePair> AssociateGreedy(const std::vector<double>& t_gt, const std::vector<double>& t_est,
                                      double max_dt) {
  // Candidates (|dt|, gt index, est index), sorted lexicographically.
  std::vector<std::tuple<double, size_t, size_t>> candidates;
  for (size_t a = 0; a < t_gt.size(); ++a) {
    const auto first = std::lower_bound(t_est.begin(), t_est.end(), t_gt[a] - 2 * max_dt);
    for (auto it = first; it != t_est.end() && *it < t_gt[a] + 2 * max_dt; ++it) {
      const double dt = std::abs(t_gt[a] - *it);
      if (dt < max_dt) candidates.emplace_back(dt, a, static_cast<size_t>(it - t_est.begin()));
    }
  }
  std::sort(candidates.begin(), candidates.end());
  std::vector<bool> gt_used(t_gt.size(), false), est_used(t_est.size(), false);
  std::vector<PosePair> pairs;
  for (const auto& [dt, a, b] : candidates) {
    if (gt_used[a] || est_used[b]) continue;
    gt_used[a] = true;
    est_used[b] = true;
    pairs.push_back({a, b});
  }
  std::sort(pairs.begin(), pairs.end(),
            [](const PosePair& x, const PosePair& y) { return x.gt != y.gt ? x.gt < y.gt : x.est < y.est; });
  return pairs;
}

}  // namespace

std::string ToString(AssociationMethod method) {
  switch (method) {
    case AssociationMethod::kNearest:
      return "nearest";
    case AssociationMethod::kGreedyUnique:
      return "greedy";
  }
  return "unknown";
}

std::vector<PosePair> AssociateStamps(const std::vector<double>& t_gt_s, const std::vector<double>& t_est_s,
                                      const AssociationOptions& options) {
  if (!(options.max_dt_s > 0) || !std::isfinite(options.max_dt_s))
    throw InputError("association max_dt must be positive and finite");
  if (t_gt_s.empty() || t_est_s.empty()) return {};
  if (options.method == AssociationMethod::kGreedyUnique) return AssociateGreedy(t_gt_s, t_est_s, options.max_dt_s);
  return AssociateNearest(t_gt_s, t_est_s, options.max_dt_s);
}

std::vector<PosePair> Associate(const Trajectory& gt, const Trajectory& est, const AssociationOptions& options) {
  const auto stamps = [](const Trajectory& tr) {
    std::vector<double> t;
    t.reserve(tr.poses.size());
    for (const auto& p : tr.poses) t.push_back(p.t_s);
    return t;
  };
  return AssociateStamps(stamps(gt), stamps(est), options);
}

}  // namespace vif::eval
