#pragma once
/// \file
/// Square-root marginalisation on the window's graph: which residuals a marginalisation
/// folds and in what column order (CollectFold), and the fold itself (FoldLeadingColumns),
/// apart from the Smoother that decides what leaves and makes the prior.

#include <Eigen/Core>
#include <functional>
#include <vector>

#include "window_graph.h"

namespace vif::window {

/// The residuals that touch a leaving block, and the blocks they touch: the leaving ones
/// and the kept ones, each in the order the residuals first name them.
struct Fold {
  std::vector<size_t> residuals;  ///< indices into Graph::residuals, ascending
  std::vector<BlockRef> leaving;
  std::vector<BlockRef> kept;
  /// The columns of the fold: leaving blocks first, then kept.
  std::vector<BlockRef> Order() const;
  /// The leaving blocks' tangent dimension m (the columns FoldLeadingColumns eliminates).
  int LeavingDim(const Graph& graph) const;
};

/// The Fold of the blocks for which `leaves` is true.
Fold CollectFold(const Graph& graph, const std::function<bool(const BlockRef&)>& leaves);

/// Square-root marginalisation of the first m columns of the whitened rows \f$ [A\ r] \f$:
/// a column-pivoted QR \f$ A_m = Q R \f$ rotates the rows, and the last
/// \f$ \mathrm{rows} - \mathrm{rank}(A_m) \f$ of \f$ Q^\top [A_{\bar m}\ r] \f$ no longer see the
/// leaving columns: they are the prior \f$ [J\ r_0] \f$ on the others, with information
/// \f$ J^\top J = H_{\bar m \bar m} - H_{\bar m m} H_{mm}^{-1} H_{m \bar m} \f$ (the Schur complement,
/// without forming H, so the condition number is not squared). A second QR compresses
/// them to at most their number of columns; m = 0 only compresses.
Eigen::MatrixXd FoldLeadingColumns(const Eigen::MatrixXd& A, const Eigen::VectorXd& r, int m);

}  // namespace vif::window
