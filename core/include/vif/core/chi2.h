#pragma once
/// \file
/// χ² distribution helpers for Mahalanobis gating and NEES bands.

namespace vif {

/// CDF of the χ² distribution with `dof` degrees of freedom at x (regularised lower
/// incomplete gamma P(dof/2, x/2), by its power series).
double Chi2Cdf(double x, int dof);

/// Quantile: the x with Chi2Cdf(x, dof) = p, for p in (0, 1), by bisection to 1e-12.
double Chi2Quantile(double p, int dof);

}  // namespace vif
