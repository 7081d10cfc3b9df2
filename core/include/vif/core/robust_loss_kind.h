#pragma once
/// \file
/// Which robust loss the vision residuals use (YAML `smoother.loss`), apart from the run
/// configuration, so that the factors' loss maker needs only this.

#include <string>

namespace vif {

/// The robust loss on the vision residuals. YAML: `huber` | `cauchy` | `none`.
enum class RobustLoss {
  kHuber,   ///< quadratic inside the scale, linear outside
  kCauchy,  ///< logarithmic outside the scale
  kNone,    ///< plain least squares
};

/// `huber`, `cauchy` or `none`.
std::string ToString(RobustLoss loss);

}  // namespace vif
