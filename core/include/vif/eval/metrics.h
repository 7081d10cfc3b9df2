#pragma once
/// \file
/// Summary statistics of a set of non-negative errors (ATE, RPE, angles), and the
/// percentile of timings and counts.

#include <cstddef>
#include <vector>

namespace vif::eval {

/// Statistics of errors \f$ e_1..e_n \f$. All NaN when count is 0.
struct ErrorStats {
  size_t count = 0;
  double rmse = 0;    ///< \f$ \sqrt{\frac1n\sum e_i^2} \f$
  double mean = 0;    ///< \f$ \frac1n\sum e_i \f$
  double median = 0;  ///< middle value; mean of the two middle values when n is even
  double std = 0;     ///< population standard deviation \f$ \sqrt{\frac1n\sum (e_i-\bar e)^2} \f$
  double min = 0;
  double max = 0;
  double sse = 0;  ///< \f$ \sum e_i^2 \f$
};

/// Computes ErrorStats of `errors` (any order; not modified).
ErrorStats ComputeErrorStats(const std::vector<double>& errors);

/// The p-quantile of `values` (p in [0, 1]) by linear interpolation between neighbouring
/// sorted values: p = 0.5 is the median, 1 the maximum. 0 when `values` is empty.
double Percentile(std::vector<double> values, double p);

}  // namespace vif::eval
