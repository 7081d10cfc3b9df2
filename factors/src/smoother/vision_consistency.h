#pragma once
/// \file
/// Whether the window's predicted pixels and innovation covariances S still explain its
/// images, and so whether its χ² gate can be trusted to pick an image's inliers.
///
/// Judging. An image is judged when at least kMinJudged of its matched features have a
/// prediction. It is consistent when more than half of them pass the gate
/// νᵀS⁻¹ν ≤ χ²₂: a consistent estimate passes about 999 in 1000 (gate 0.999), and moved
/// or mismatched features refuse themselves without tipping the count, but a diverging
/// estimate, or a stream of garbage features, does. After kImagesToDistrust inconsistent
/// images in a row the window distrusts S.
///
/// Distrust. The gate then decides an image only when its count cannot be chance: it
/// agrees with the state when more than half of its judged features pass the gate inside
/// ellipses that each cover less than kMaxChance of the image (the ellipse
/// νᵀS⁻¹ν ≤ χ²₂ has area π χ²₂ √det S, so a uniformly random pixel falls in it with that
/// share of the image): an S grown by a long flight without vision lets garbage pass,
/// but not the count. An image that does not agree is used only on its 1-point RANSAC
/// consensus (OnePointRansac on the predicted pixels, the EKF's rule at a wider
/// threshold, kConsensusThresholdScale), which decides in pixels, or not at all. After
/// kImagesToTrust agreeing images in a row the window trusts S again. Images not judged
/// count for neither.
///
/// On a flight whose predictions are consistent the rule never engages, and the window
/// is unchanged by it.

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>

namespace vif {

class VisionConsistency {
 public:
  static constexpr int kMinJudged = 4;         ///< fewer features with a prediction say too little
  static constexpr int kImagesToDistrust = 3;  ///< inconsistent images in a row before S is distrusted
  static constexpr int kImagesToTrust = 3;     ///< agreeing images in a row before it is trusted again
  /// Largest share of the image a gate ellipse may cover for its pass to count while S is
  /// distrusted: more than half of 4 garbage features pass by chance in 1 image in 2000.
  static constexpr double kMaxChance = 0.05;
  /// The consensus threshold, in multiples of the EKF's (ekf.ransac_threshold_px): the
  /// window's hypotheses are linearised at a prediction already found off by more than
  /// its S, so one feature's correction leaves the others further from their pixels than
  /// the EKF's consistent prediction does. After the window diverged on good images
  /// (Smoother.VisionGateRefusesOutliersInKnownAssociations, 20 px off), needing
  /// kMinSupport, it found no consensus at 4 px (0.26 m RMS after), and one at 5 to 10 px
  /// (3 mm); at the EKF's 2 px none, even needing 3 (0.12 m).
  static constexpr double kConsensusThresholdScale = 3;
  /// Features a consensus needs, the hypothesis's own included: three others within 6 px
  /// of one hypothesis among 20 garbage features happen by chance in 1 image in 16000
  /// (320 x 240 px), two others in 1 in 135.
  static constexpr size_t kMinSupport = 4;

  /// `gate_chi2`: the 2-dof χ² bound of the vision gate; `image_area_px2`: width x height.
  VisionConsistency(double gate_chi2, double image_area_px2) : gate_chi2_(gate_chi2), image_area_px2_(image_area_px2) {}

  /// Whether the window distrusts its S.
  bool distrusting() const { return distrusting_; }
  /// Times the window came to distrust its S.
  int64_t episodes() const { return episodes_; }

  /// Judges one matched feature of the current image from its νᵀS⁻¹ν `nis` and S: true
  /// when it passes the gate.
  bool Judge(double nis, const Eigen::Matrix2d& S);
  /// Whether the current image, judged so far, agrees with the state beyond chance (see
  /// the file comment).
  bool Agrees() const { return judged_ >= kMinJudged && 2 * passed_unlikely_ > judged_; }
  /// Ends the current image.
  void EndImage();

 private:
  double gate_chi2_;
  double image_area_px2_;
  bool distrusting_ = false;
  int inconsistent_run_ = 0;  ///< while trusting: inconsistent images in a row
  int agreeing_run_ = 0;      ///< while distrusting: agreeing images in a row
  int64_t episodes_ = 0;
  // The current image.
  int judged_ = 0;
  int passed_ = 0;
  int passed_unlikely_ = 0;  ///< passed inside an ellipse of under kMaxChance of the image
};

}  // namespace vif
