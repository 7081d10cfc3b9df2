#pragma once
/// \file
/// Jacobian checks for any Ceres cost function on vif's parameter blocks: tangent
/// Jacobians (ambient × the manifold's PlusJacobian, what Ceres uses) against central
/// differences through ⊞, and ceres::GradientChecker with the real manifolds.
///
/// \code
///   vif::testing::FactorBlocks b;
///   b.AddState(x);                 // with vif's StateManifold
///   b.AddVector(X_W);              // a Euclidean block
///   EXPECT_FACTOR_JACOBIANS("MyFactor", my_factor, b, 1e-6, 1e-5);
/// \endcode

#include <ceres/cost_function.h>
#include <ceres/manifold.h>

#include <Eigen/Core>
#include <iostream>
#include <string>
#include <vector>

#include "vif/core/state.h"

namespace vif::testing {

/// The values of a cost function's parameter blocks, each with its manifold (nullptr:
/// Euclidean). The manifolds are not owned; AddState without one uses vif's
/// StateManifold, which lives as long as the program.
struct FactorBlocks {
  std::vector<Eigen::VectorXd> values;
  std::vector<const ceres::Manifold*> manifolds;

  void AddState(const State& x, const ceres::Manifold* manifold = nullptr);
  void AddVector(const Eigen::VectorXd& v);
  std::vector<const double*> Pointers() const;
  int TangentSize(size_t i) const;
};

/// The residual at the blocks' values (empty when Evaluate fails).
Eigen::VectorXd EvaluateResidual(const ceres::CostFunction& f, const FactorBlocks& b);

/// Each block's tangent Jacobian \f$ \partial r / \partial \delta_i \f$: the ambient
/// Jacobian from Evaluate times the manifold's PlusJacobian, as Ceres forms it.
std::vector<Eigen::MatrixXd> TangentJacobians(const ceres::CostFunction& f, const FactorBlocks& b);

/// Central differences of the residual through ⊞ of block i (step h).
Eigen::MatrixXd NumericTangentJacobian(const ceres::CostFunction& f, const FactorBlocks& b, size_t i, double h = 1e-6);

/// What CheckFactorJacobians measured, and whether it passed.
struct FactorJacobianCheck {
  bool ok = false;
  /// Largest entry error against central differences, \f$ |a - n| / \max(1, |n|) \f$.
  double central_difference_error = 0;
  /// ceres::GradientChecker's maximum relative error on the factor as it is.
  double checker_error = 0;
  /// The same on the factor with its residual rows mixed by a random orthogonal matrix.
  double mixed_checker_error = 0;
  /// Entries the checker flagged that are zero in exact arithmetic (below 1e-11 of the
  /// block's largest entry in both Jacobians): a purely relative test reads their
  /// rounding noise as an error.
  int structural_zeros = 0;
  std::string failures;  ///< one line per failed criterion
  /// The figures on one line, for a test's log.
  std::string Summary() const;
};

/// Checks a cost function's Jacobians at the blocks' values:
/// 1. every block's tangent Jacobian against central differences through ⊞, entry error
///    at most `central_difference_tol`;
/// 2. ceres::GradientChecker (Ridders' differences, the real manifolds) at
///    `checker_precision`: on the factor as it is it may only flag structural zeros; on
///    the factor with its residual rows mixed by a fixed random orthogonal U
///    (\f$ r \to U r \f$, \f$ J \to U J \f$, which keeps the cost and the column errors
///    but gives every structural zero a non-zero reference), it must pass outright.
FactorJacobianCheck CheckFactorJacobians(const ceres::CostFunction& f, const FactorBlocks& b,
                                         double central_difference_tol, double checker_precision, double h = 1e-6);

}  // namespace vif::testing

/// EXPECTs that `cost`'s Jacobians pass CheckFactorJacobians at `blocks`, and prints the
/// measured errors; `name` (a string) names the factor in both.
#define EXPECT_FACTOR_JACOBIANS(name, cost, blocks, central_difference_tol, checker_precision)                 \
  do {                                                                                                         \
    const ::vif::testing::FactorJacobianCheck vif_check_ =                                                     \
        ::vif::testing::CheckFactorJacobians((cost), (blocks), (central_difference_tol), (checker_precision)); \
    EXPECT_TRUE(vif_check_.ok) << (name) << ": " << vif_check_.failures;                                       \
    std::cout << "[measured] " << (name) << ": " << vif_check_.Summary() << "\n";                              \
  } while (0)
