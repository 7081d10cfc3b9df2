#pragma once
/// \file
/// Pairing estimate poses with ground-truth poses by timestamp.

#include <cstddef>
#include <string>
#include <vector>

#include "vif/io/log_types.h"

namespace vif::eval {

/// How stamps of two trajectories are paired.
enum class AssociationMethod {
  /// evo's rule: every stamp of the trajectory with fewer poses (the estimate on
  /// ties) takes the nearest stamp of the other one (the earlier on a tie) if
  /// \f$ |t_a - t_b| \le \f$ max_dt. A stamp of the longer trajectory can be
  /// used twice.
  kNearest,
  /// The TUM RGB-D benchmark's rule: all candidate pairs with
  /// \f$ |t_{gt} - t_{est}| < \f$ max_dt are taken greedily in order of
  /// increasing |Δt| (ties: earlier ground truth, then earlier estimate), each
  /// stamp at most once.
  kGreedyUnique,
};

/// "nearest" or "greedy".
std::string ToString(AssociationMethod method);

/// Association settings.
struct AssociationOptions {
  AssociationMethod method = AssociationMethod::kNearest;
  double max_dt_s = 0.01;  ///< largest accepted stamp difference (s), > 0
};

/// One associated pair: indices into the ground-truth and estimate poses.
struct PosePair {
  size_t gt = 0;
  size_t est = 0;
  bool operator==(const PosePair& o) const { return gt == o.gt && est == o.est; }
};

/// Pairs stamps `t_gt_s` with `t_est_s` (both strictly increasing, seconds).
/// Returns the pairs sorted by ground-truth index, then estimate index.
/// Throws InputError if max_dt_s is not positive and finite.
std::vector<PosePair> AssociateStamps(const std::vector<double>& t_gt_s, const std::vector<double>& t_est_s,
                                      const AssociationOptions& options);

/// AssociateStamps on the poses' stamps.
std::vector<PosePair> Associate(const Trajectory& gt, const Trajectory& est, const AssociationOptions& options);

}  // namespace vif::eval
