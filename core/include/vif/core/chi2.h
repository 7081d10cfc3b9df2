#pragma once
/// \file
/// χ² distribution helpers for Mahalanobis gating and NEES bands.

namespace vif {

/// CDF of the χ² distribution with `dof` = k degrees of freedom at x, the regularised lower
/// incomplete gamma \f$ F_k(x) = P(k/2,\, x/2) \f$, by its power series.
double Chi2Cdf(double x, int dof);

/// Quantile \f$ \chi^2_k(p) = F_k^{-1}(p) \f$: the x with Chi2Cdf(x, dof) = p, for p in (0, 1),
/// by bisection to 1e-12.
double Chi2Quantile(double p, int dof);

}  // namespace vif
