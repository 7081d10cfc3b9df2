#include "vif/factors/robust_loss.h"

#include <cmath>

#include "vif/core/error.h"

namespace vif {

std::unique_ptr<ceres::LossFunction> MakeLoss(const std::string& name, double scale) {
  if (name == "none") return nullptr;
  if (name != "huber" && name != "cauchy") {
    throw ConfigError({{"", "loss", "unknown robust loss '" + name + "' (huber, cauchy or none)"}});
  }
  if (!(scale > 0) || !std::isfinite(scale)) {
    throw ConfigError(
        {{"", "loss",
          "the scale of the " + name + " loss must be > 0, got " + std::to_string(scale)}});
  }
  if (name == "huber") return std::make_unique<ceres::HuberLoss>(scale);
  return std::make_unique<ceres::CauchyLoss>(scale);
}

}  // namespace vif
