#pragma once
/// \file
/// The window's vision consistency: whether its predicted pixels and innovation
/// covariances S still explain the images, and the consensus check it falls back on
/// when they do not.
///
/// Rule. An image is inconsistent when at least kMinJudged of its matched features have
/// a prediction and their median normalised innovation squared νᵀS⁻¹ν is above the χ²
/// gate (more than half of them refused by it). After kImagesToDistrust inconsistent
/// images in a row the window distrusts its S: each image's vision is then used only
/// where one single feature's update brings others to their observed pixels (the EKF's
/// 1-point RANSAC on the predicted pixels, Civera et al. 2010, with its inlier threshold
/// `ekf.ransac_threshold_px`), which an S grown or shrunk by a diverging estimate does
/// not decide. After kImagesToTrust images in a row with a consensus and a consistent
/// median, it trusts S again. Images with fewer judged features count for neither.
/// On a flight whose predictions are consistent the rule never engages, and the window
/// is unchanged by it.

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <utility>
#include <vector>

#include "vif/core/camera.h"
#include "vif/core/feature_models.h"
#include "vif/core/state.h"

namespace vif {

/// One feature's predicted pixel and its linearisation against the joint covariance the
/// prediction was made from.
struct FeatureLinearization {
  Eigen::Vector2d uv_px = Eigen::Vector2d::Zero();  ///< predicted pixel
  Eigen::Matrix2d S = Eigen::Matrix2d::Identity();  ///< innovation covariance (px²)
  /// ∂uv/∂[δx, δy]: the vehicle's 18 tangent columns, then the feature's `dim`.
  Eigen::Matrix<double, 2, Eigen::Dynamic> H;
  Eigen::Index offset = 0;  ///< the feature's first row in the joint covariance
  int dim = 6;              ///< 6 inverse depth, 3 Euclidean
  Eigen::Matrix<double, 6, 1> y = Eigen::Matrix<double, 6, 1>::Zero();  ///< its parameters at the prediction
};

class VisionConsistency {
 public:
  static constexpr int kMinJudged = 4;         ///< fewer matched features say too little
  static constexpr int kImagesToDistrust = 3;  ///< inconsistent images in a row before S is distrusted
  static constexpr int kImagesToTrust = 3;     ///< consistent images with a consensus before it is trusted again
  static constexpr int kMinSupport = 3;        ///< features a consensus needs (the hypothesis's own included)

  /// `gate_chi2`: the 2-dof χ² bound of the vision gate; `consensus_px`: the inlier
  /// threshold of the consensus check (px).
  VisionConsistency(double gate_chi2, double consensus_px);

  /// Whether the window currently distrusts its S (consensus required).
  bool distrusting() const { return distrusting_; }
  /// Times the window came to distrust its S.
  int64_t episodes() const { return episodes_; }

  /// Ends an image: `nis` is νᵀS⁻¹ν of each matched feature with a prediction;
  /// `consensus` whether the image had a consensus (only read while distrusting).
  void EndImage(std::vector<double> nis, bool consensus);

  /// Keeps the prediction of the image at `t_ns` for Consensus: the predicted vehicle `x`,
  /// the joint covariance `P` of it and the features, and each feature's linearisation by
  /// track id.
  void KeepPrediction(int64_t t_ns, const State& x, Eigen::MatrixXd P,
                      std::map<int64_t, FeatureLinearization> by_id);

  /// The largest set of `observed` (track id and pixel; indices returned) that one single
  /// feature's update, x ⊞ δ with δ = P Hₖᵀ Sₖ⁻¹ νₖ over the vehicle and every feature,
  /// predicts within the threshold of their observed pixels, on the prediction kept for
  /// the image at `t_ns` (none kept for it: no consensus);
  /// every feature is tried as the hypothesis, in order (deterministic). Empty when the
  /// best set is smaller than kMinSupport. Observations without a kept prediction are in
  /// no set.
  std::vector<size_t> Consensus(int64_t t_ns, const std::vector<std::pair<int64_t, Eigen::Vector2d>>& observed,
                                const CameraExtrinsics& extrinsics, const CameraIntrinsics& camera) const;

 private:
  double gate_chi2_;
  double consensus_px2_;
  bool distrusting_ = false;
  int inconsistent_run_ = 0;
  int trusted_run_ = 0;
  int64_t episodes_ = 0;
  int64_t t_ns_ = -1;  ///< stamp of the kept prediction
  State x_;
  Eigen::MatrixXd P_;
  std::map<int64_t, FeatureLinearization> by_id_;
};

}  // namespace vif
