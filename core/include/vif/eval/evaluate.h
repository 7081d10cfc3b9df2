#pragma once
/// \file
/// Trajectory evaluation: association, alignment, ATE, rotation error, RPE,
/// NEES and coverage, and their JSON form.
///
/// Error definitions, for associated pairs i with ground truth \f$ (p^G_i, R^G_i) \f$
/// and estimate \f$ (p^E_i, R^E_i) \f$ moved into G by the alignment T_GE:
/// - ATE: \f$ e_i = \| T_{GE}(p^E_i) - p^G_i \| \f$ (m); per-axis RMS of the difference.
/// - rotation: \f$ \angle\big((R^G_i)^T R_{GE} R^E_i\big) \f$ (deg).
/// - RPE at length d: for every pair i, j is the first later pair whose travelled
///   ground-truth distance \f$ \sum_{k=i}^{j-1}\|p^G_{k+1}-p^G_k\| \ge d \f$;
///   error \f$ \Delta = (G_i^{-1}G_j)^{-1}(E_i^{-1}E_j) \f$ with poses as SE(3)
///   (estimate aligned first, so sim3 scale is corrected); translation error
///   \f$ \|t(\Delta)\| \f$ (m), rotation error \f$ \angle R(\Delta) \f$ (deg).
/// - NEES (when the estimate has covariances, tangent [δp world, δθ right/body]):
///   \f$ \delta p = p^G - p^E \f$, \f$ \delta\theta = \mathrm{Log}((R^E)^T R^G) \f$, the
///   covariance moved into G (\f$ P_{pp} \to s^2 R P_{pp} R^T \f$,
///   \f$ P_{p\theta} \to s R P_{p\theta} \f$); pose NEES \f$ \delta^T P^{-1}\delta \f$ (6-DoF),
///   position and rotation NEES from their 3x3 blocks. Consistent => means 6, 3, 3.
/// - coverage: the part of the time observed by the ground truth that is also
///   covered by associated estimates. Stamps of a trajectory cover the
///   intervals between consecutive stamps at most coverage_max_gap_s apart;
///   coverage = |estimate cover ∩ ground-truth cover| / |ground-truth cover|.
///   Gaps in the ground truth (motion-capture dropouts, e.g. 20 s of the TUM
///   fr2/desk sequence) therefore do not count against the estimate.

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "vif/eval/alignment.h"
#include "vif/eval/association.h"
#include "vif/eval/metrics.h"
#include "vif/io/json_fwd.h"
#include "vif/io/log_types.h"

namespace vif::eval {

/// What Evaluate does.
struct EvaluationOptions {
  AssociationOptions association;
  AlignmentMode alignment = AlignmentMode::kPosYaw;
  std::vector<double> rpe_lengths_m;     ///< RPE sub-trajectory lengths (m), each > 0, distinct
  double coverage_max_gap_s = 1.0;       ///< longer gaps between stamps do not count as covered
  std::string gt_name = "ground truth";  ///< used in error messages (e.g. the file path)
  std::string est_name = "estimate";     ///< used in error messages
};

/// RPE statistics for one sub-trajectory length.
struct RpeStats {
  double length_m = 0;
  ErrorStats translation_m;  ///< \f$ \|t(\Delta)\| \f$ (m)
  ErrorStats rotation_deg;   ///< \f$ \angle R(\Delta) \f$ (deg)
};

/// NEES means over the pairs whose covariance is positive definite.
struct NeesStats {
  size_t count = 0;          ///< pairs used
  size_t skipped = 0;        ///< pairs whose covariance was not positive definite
  double pose_mean = 0;      ///< 6-DoF, ideally 6
  double position_mean = 0;  ///< 3-DoF, ideally 3
  double rotation_mean = 0;  ///< 3-DoF, ideally 3
};

/// Everything Evaluate computes.
struct EvaluationResult {
  size_t gt_poses = 0;
  size_t est_poses = 0;
  size_t pairs = 0;
  AssociationOptions association;
  double coverage = 0;  ///< in [0, 1]
  AlignmentMode alignment = AlignmentMode::kPosYaw;
  Similarity3 transform;  ///< T_GE applied to the estimate
  double scale = 1;       ///< transform.scale (1 unless sim3)
  /// Scale s of the sim3 alignment of the same pairs, whatever `alignment` is:
  /// \f$ p_G = s R p_E + t \f$, so s > 1 means the estimate's trajectory is smaller than
  /// the ground truth's (by the factor 1/s). Unset when the positions do not fix a sim3
  /// alignment (fewer than 3 pairs, or too little spread).
  std::optional<double> sim3_scale;
  ErrorStats ate_m;                                     ///< ATE statistics (m)
  Eigen::Vector3d rms_xyz_m = Eigen::Vector3d::Zero();  ///< per-axis RMS of the ATE vector
  ErrorStats rotation_deg;                              ///< absolute rotation error statistics (deg)
  std::vector<RpeStats> rpe;                            ///< one per requested length, in the requested order
  std::optional<NeesStats> nees;                        ///< set when the estimate carries covariances
  std::vector<PosePair> pair_indices;                   ///< the associated pairs
  std::vector<double> ate_errors_m;                     ///< ATE per pair, in pair order
};

/// Associates, aligns and computes all metrics of `est` against `gt`.
/// Throws vif::InputError(options.est_name, 0, why) when no pair is found or
/// there are too few pairs for the alignment, and InputError on bad
/// options or covariances whose count differs from the poses'.
EvaluationResult Evaluate(const Trajectory& gt, const Trajectory& est, const EvaluationOptions& options);

/// JSON form. Keys, in order: pairs, coverage, ate_rmse_m, ate_mean_m,
/// ate_median_m, ate_max_m, rms_xyz_m [x,y,z], rot_rmse_deg, scale, sim3_scale,
/// rpe {"<length m>": {rmse, mean, median, max, min, std, count, rot_rmse_deg,
/// rot_mean_deg}}, then ate_min_m, ate_std_m, ate_sse_m2, rot_mean_deg,
/// rot_max_deg, nees (null or {count, skipped, pose_mean, position_mean,
/// rotation_mean}), alignment, association, max_dt_s, gt_poses, est_poses,
/// transform {scale, R_G_E (row-major 3x3), t_G_E}. Undefined numbers are null.
json::Value ToJson(const EvaluationResult& result);

/// The key used for an RPE length in ToJson: shortest exact decimal without
/// exponent, e.g. "1", "0.5", "1000000".
std::string RpeLengthKey(double length_m);

}  // namespace vif::eval
