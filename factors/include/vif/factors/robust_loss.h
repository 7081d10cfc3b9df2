#pragma once
/// \file
/// Robust losses for the vision residuals (config: `smoother.loss`).

#include <ceres/loss_function.h>

#include <memory>

#include "vif/core/robust_loss_kind.h"

namespace vif {

/// The loss ρ(s) on the squared whitened residual \f$ s = |r|^2 \f$, with scale a (in
/// whitened units, i.e. σ's): huber \f$ \rho = s \f$ for \f$ s \le a^2 \f$, else
/// \f$ 2a\sqrt{s} - a^2 \f$; cauchy \f$ \rho = a^2 \log(1 + s/a^2) \f$; none returns nullptr
/// (Ceres' plain least squares). Hand the pointer to Problem::AddResidualBlock with
/// release(): the problem takes ownership. Throws ConfigError (key "loss") on a scale
/// that is not > 0.
std::unique_ptr<ceres::LossFunction> MakeLoss(RobustLoss loss, double scale);

}  // namespace vif
