#include "vif/factors/robust_loss.h"

#include <cmath>

#include "vif/core/error.h"

namespace vif {

std::unique_ptr<ceres::LossFunction> MakeLoss(RobustLoss loss, double scale) {
  if (loss == RobustLoss::kNone) return nullptr;
  if (!(scale > 0) || !std::isfinite(scale)) {
    throw ConfigError(
        {{"", "loss", "the scale of the " + ToString(loss) + " loss must be > 0, got " + std::to_string(scale)}});
  }
  if (loss == RobustLoss::kHuber) return std::make_unique<ceres::HuberLoss>(scale);
  return std::make_unique<ceres::CauchyLoss>(scale);
}

}  // namespace vif
