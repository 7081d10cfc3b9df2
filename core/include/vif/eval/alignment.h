#pragma once
/// \file
/// Aligning an estimated trajectory to ground truth before computing errors.
///
/// All alignments find the similarity \f$ T_{GE} = (s, R_{GE}, t_{GE}) \f$ from
/// the estimate's world E into the ground truth's world G that minimises
/// \f$ \sum_i \| p^G_i - (s R_{GE}\, p^E_i + t_{GE}) \|^2 \f$ over associated
/// positions, restricted per mode.

#include <Eigen/Core>
#include <optional>
#include <string>

#include "vif/io/log_types.h"

namespace vif::eval {

/// Which transform is estimated.
enum class AlignmentMode {
  kNone,    ///< identity
  kSe3,     ///< rotation + translation (Umeyama, s = 1)
  kSim3,    ///< rotation + translation + scale (Umeyama)
  kPosYaw,  ///< translation + yaw about the (gravity-aligned) world z axis, s = 1
};

/// "none", "se3", "sim3" or "posyaw".
std::string ToString(AlignmentMode mode);

/// Inverse of ToString; std::nullopt for any other text.
std::optional<AlignmentMode> ParseAlignmentMode(const std::string& text);

/// Least RMS spread (m) of the associated positions, in each trajectory, along the
/// directions an alignment needs: the second principal axis for se3 and sim3 (a rotation
/// is fixed by two directions), the first horizontal one for posyaw. Below it the
/// rotation and scale would be fixed by noise (a standing estimate 1 cm off the ground
/// truth gets scale 0 and ATE 0 from sim3), so the alignment is refused.
inline constexpr double kMinAlignmentSpreadM = 0.01;

/// Fewest associated positions a mode needs (0, 3, 3, 2).
size_t MinimumPoints(AlignmentMode mode);

/// Similarity transform from the estimate's world E to the ground truth's G:
/// \f$ p^G = s R_{GE} p^E + t_{GE} \f$, \f$ q_{G\cdot} = q_{GE} \otimes q_{E\cdot} \f$.
struct Similarity3 {
  double scale = 1;
  Eigen::Matrix3d R_G_E = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t_G_E = Eigen::Vector3d::Zero();

  /// \f$ s R_{GE} p^E + t_{GE} \f$.
  Eigen::Vector3d Apply(const Eigen::Vector3d& p_E) const { return scale * R_G_E * p_E + t_G_E; }
  /// The pose moved into G: position as Apply, orientation \f$ R_{GE} R_{E\cdot} \f$.
  TrajectoryPose Apply(const TrajectoryPose& pose_E) const;
};

/// Umeyama's closed form (IEEE PAMI 13(4), 1991), by Eigen::umeyama: with centred points and
/// \f$ \Sigma = \frac1n \sum (p^G_i-\mu_G)(p^E_i-\mu_E)^T = U D V^T \f$,
/// \f$ R = U S V^T \f$ (S = diag(1,1,±1) making det R = +1),
/// \f$ s = \mathrm{tr}(DS)/\sigma_E^2 \f$ if `with_scale` else 1,
/// \f$ t = \mu_G - s R \mu_E \f$. Columns of `p_E` and `p_G` are paired.
/// Throws InputError on size mismatch, fewer than 3 points, or either
/// point set spreading less than kMinAlignmentSpreadM off its main axis.
Similarity3 AlignUmeyama(const Eigen::Matrix3Xd& p_E, const Eigen::Matrix3Xd& p_G, bool with_scale);

/// 4-DoF closed form: yaw \f$ \psi \f$ about z and translation, s = 1. With
/// centred points a, b (a from G, b from E),
/// \f$ \psi = \mathrm{atan2}(\sum a_y b_x - a_x b_y,\ \sum a_x b_x + a_y b_y) \f$,
/// \f$ t = \mu_G - R_z(\psi)\mu_E \f$. Needs gravity-aligned worlds (z up in both).
/// Throws InputError on size mismatch, fewer than 2 points, or either
/// point set spreading less than kMinAlignmentSpreadM horizontally.
Similarity3 AlignPositionYaw(const Eigen::Matrix3Xd& p_E, const Eigen::Matrix3Xd& p_G);

/// Dispatches on `mode` (kNone gives the identity).
Similarity3 Align(const Eigen::Matrix3Xd& p_E, const Eigen::Matrix3Xd& p_G, AlignmentMode mode);

}  // namespace vif::eval
