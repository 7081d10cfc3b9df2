#include "vif/core/chi2.h"

#include <cassert>
#include <cmath>

namespace vif {

double Chi2Cdf(double x, int dof) {
  assert(dof > 0);
  if (x <= 0) return 0.0;
  const double a = 0.5 * dof;
  const double z = 0.5 * x;
  // P(a, z) = z^a e^{-z} / Γ(a + 1) · Σ_n z^n / ((a+1)...(a+n)).
  double term = 1.0;
  double sum = 1.0;
  for (int n = 1; n < 10000; ++n) {
    term *= z / (a + n);
    sum += term;
    if (term < 1e-17 * sum) break;
  }
  const double log_p = a * std::log(z) - z - std::lgamma(a + 1.0) + std::log(sum);
  const double p = std::exp(log_p);
  return p > 1.0 ? 1.0 : p;
}

double Chi2Quantile(double p, int dof) {
  assert(p > 0 && p < 1 && dof > 0);
  double lo = 0.0, hi = dof + 10.0 * std::sqrt(2.0 * dof) + 100.0;
  while (Chi2Cdf(hi, dof) < p) hi *= 2;
  for (int i = 0; i < 200 && hi - lo > 1e-12 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (Chi2Cdf(mid, dof) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace vif
