#include "vif/testing/numerical_derivative.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace vif::testing {

Eigen::MatrixXd NumericJacobian(const std::function<Eigen::VectorXd(const Eigen::VectorXd&)>& f, int n, double h) {
  const Eigen::VectorXd f0 = f(Eigen::VectorXd::Zero(n));
  Eigen::MatrixXd J(f0.size(), n);
  for (int i = 0; i < n; ++i) {
    Eigen::VectorXd d = Eigen::VectorXd::Zero(n);
    d[i] = h;
    const Eigen::VectorXd fp = f(d);
    d[i] = -h;
    const Eigen::VectorXd fm = f(d);
    J.col(i) = (fp - fm) / (2 * h);
  }
  return J;
}

Eigen::MatrixXd NumericJacobianThroughPlus(const std::function<Eigen::VectorXd(const State&)>& f, const State& x,
                                           double h) {
  return NumericJacobian([&](const Eigen::VectorXd& d) { return f(x.Plus(TangentVector<double>(d))); }, Tangent::kDim,
                         h);
}

TangentMatrix NumericStateMapJacobian(const std::function<State(const State&)>& g, const State& x, double h) {
  const State g0 = g(x);
  return NumericJacobian(
      [&](const Eigen::VectorXd& d) -> Eigen::VectorXd { return g(x.Plus(TangentVector<double>(d))).Minus(g0); },
      Tangent::kDim, h);
}

JacobianComparison CompareJacobians(const Eigen::MatrixXd& analytic, const Eigen::MatrixXd& numeric, double tol) {
  JacobianComparison c;
  std::ostringstream m;
  if (analytic.rows() != numeric.rows() || analytic.cols() != numeric.cols()) {
    m << "analytic is " << analytic.rows() << " x " << analytic.cols() << ", numeric " << numeric.rows() << " x "
      << numeric.cols();
    c.message = m.str();
    return c;
  }
  for (int i = 0; i < analytic.rows(); ++i) {
    for (int j = 0; j < analytic.cols(); ++j) {
      const double e = std::abs(analytic(i, j) - numeric(i, j)) / std::max(1.0, std::abs(numeric(i, j)));
      if (!(e <= c.worst)) {  // NaN counts as the worst
        c.worst = e;
        c.row = i;
        c.col = j;
      }
    }
  }
  c.ok = c.worst <= tol;
  if (!c.ok) {
    m << "worst Jacobian entry (" << c.row << "," << c.col << ") analytic " << analytic(c.row, c.col) << " numeric "
      << numeric(c.row, c.col) << " (relative error " << c.worst << ", tolerance " << tol << ")\nanalytic:\n"
      << analytic << "\nnumeric:\n"
      << numeric;
  }
  c.message = m.str();
  return c;
}

}  // namespace vif::testing
