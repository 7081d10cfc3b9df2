#pragma once
/// \file
/// Marginal covariance of a few parameter blocks of a ceres::Problem at its current
/// values, in tangent space, from one sparse Cholesky factorisation.
///
/// With the whitened (and robustified) Jacobian \f$ J \f$ of every residual, in the
/// tangent coordinates of every variable block, the Gauss-Newton information is
/// \f$ H = J^\top J \f$. Order the targets last, \f$ H = \begin{bmatrix} A & B \\ B^\top & C
/// \end{bmatrix} \f$, and factor \f$ H = L L^\top \f$; the bottom-right block \f$ L_{tt} \f$ of
/// \f$ L \f$ is the Cholesky factor of the Schur complement \f$ C - B^\top A^{-1} B \f$, so
/// the targets' marginal covariance is
/// \f[ \Sigma_{tt} = (L_{tt} L_{tt}^\top)^{-1}. \f]
/// The rest of the ordering is AMD, so the factorisation costs about one solver
/// iteration. Units are those of the blocks' tangents (for a State: rad, m, m/s, ...).

#include <ceres/problem.h>

#include <Eigen/Core>
#include <optional>
#include <vector>

namespace vif {

/// Joint marginal covariance of `targets` (tangent space, in the order given). `blocks`
/// lists every parameter block of the problem in the caller's order (the targets among
/// them are skipped, and so are blocks held constant): the order fixes the floating-point
/// operations, so it must not come from ceres::Problem::GetParameterBlocks, which orders
/// by memory address and would make the result differ from run to run. Empty when the
/// information is not positive definite (the marginal is then undefined).
std::optional<Eigen::MatrixXd> MarginalCovariance(ceres::Problem& problem, const std::vector<double*>& blocks,
                                                  const std::vector<double*>& targets);

}  // namespace vif
