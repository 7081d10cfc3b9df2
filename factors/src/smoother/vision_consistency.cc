#include "vision_consistency.h"

#include <Eigen/LU>
#include <cmath>

namespace vif {

bool VisionConsistency::Judge(double nis, const Eigen::Matrix2d& S) {
  ++judged_;
  if (nis > gate_chi2_) return false;
  ++passed_;
  const double chance = M_PI * gate_chi2_ * std::sqrt(S.determinant()) / image_area_px2_;
  if (chance < kMaxChance) ++passed_unlikely_;
  return true;
}

void VisionConsistency::EndImage() {
  if (judged_ >= kMinJudged) {
    if (!distrusting_) {
      inconsistent_run_ = 2 * passed_ > judged_ ? 0 : inconsistent_run_ + 1;
      if (inconsistent_run_ >= kImagesToDistrust) {
        distrusting_ = true;
        agreeing_run_ = 0;
        ++episodes_;
      }
    } else {
      agreeing_run_ = Agrees() ? agreeing_run_ + 1 : 0;
      if (agreeing_run_ >= kImagesToTrust) {
        distrusting_ = false;
        inconsistent_run_ = 0;
      }
    }
  }
  judged_ = passed_ = passed_unlikely_ = 0;
}

}  // namespace vif
