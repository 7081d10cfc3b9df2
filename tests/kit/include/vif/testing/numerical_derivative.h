#pragma once
/// \file
/// Numerical derivatives through the state's ⊞ / ⊟ (right perturbation), the reference
/// that analytic tangent-space Jacobians are tested against.

#include <Eigen/Core>
#include <functional>
#include <string>

#include "vif/core/state.h"

namespace vif::testing {

/// Central differences of \f$ f: \mathbb{R}^n \to \mathbb{R}^m \f$ at 0:
/// \f$ J_{:,k} = (f(h e_k) - f(-h e_k)) / 2h \f$. `f` takes a tangent step.
Eigen::MatrixXd NumericJacobian(const std::function<Eigen::VectorXd(const Eigen::VectorXd&)>& f, int n,
                                double h = 1e-6);

/// \f$ \partial f(x \boxplus \delta) / \partial \delta \f$ at \f$ \delta = 0 \f$, by central
/// differences, for a vector function of a State.
Eigen::MatrixXd NumericJacobianThroughPlus(const std::function<Eigen::VectorXd(const State&)>& f, const State& x,
                                           double h = 1e-6);

/// The tangent Jacobian of a map of states,
/// \f$ \partial\, (g(x \boxplus \delta) \boxminus g(x)) / \partial \delta \f$ at 0.
TangentMatrix NumericStateMapJacobian(const std::function<State(const State&)>& g, const State& x, double h = 1e-6);

/// The largest entry error of `analytic` against `numeric`, each entry's
/// \f$ |a - n| / \max(1, |n|) \f$, with where it is; `ok` when it is at most `tol` and the
/// shapes agree. `message` prints both matrices when it is not.
struct JacobianComparison {
  bool ok = false;
  double worst = 0;
  int row = 0, col = 0;
  std::string message;
};
JacobianComparison CompareJacobians(const Eigen::MatrixXd& analytic, const Eigen::MatrixXd& numeric, double tol);

}  // namespace vif::testing

/// Fails (EXPECT) when analytic and numeric Jacobians differ by more than
/// tol · max(1, |numeric|) in any entry; `what` names them in the message.
#define EXPECT_JACOBIAN_NEAR(analytic, numeric, tol, what)              \
  do {                                                                  \
    const ::vif::testing::JacobianComparison vif_cmp_ =                 \
        ::vif::testing::CompareJacobians((analytic), (numeric), (tol)); \
    EXPECT_TRUE(vif_cmp_.ok) << (what) << ": " << vif_cmp_.message;     \
  } while (0)
