#include "square_root_marginalization.h"

#include <Eigen/QR>
#include <algorithm>

namespace vif::window {

std::vector<BlockRef> Fold::Order() const {
  std::vector<BlockRef> order = leaving;
  order.insert(order.end(), kept.begin(), kept.end());
  return order;
}

int Fold::LeavingDim(const Graph& graph) const {
  int m = 0;
  for (const auto& b : leaving) m += graph.TangentSize(b);
  return m;
}

Fold CollectFold(const Graph& graph, const std::function<bool(const BlockRef&)>& leaves) {
  Fold fold;
  for (size_t i = 0; i < graph.residuals.size(); ++i) {
    const auto& r = *graph.residuals[i];
    if (std::none_of(r.blocks.begin(), r.blocks.end(), leaves)) continue;
    fold.residuals.push_back(i);
    for (const auto& b : r.blocks) Graph::AddUniqueBlock(leaves(b) ? &fold.leaving : &fold.kept, b);
  }
  return fold;
}

Eigen::MatrixXd FoldLeadingColumns(const Eigen::MatrixXd& A, const Eigen::VectorXd& r, int m) {
  const int n = static_cast<int>(A.cols());
  const int total_rows = static_cast<int>(A.rows());
  if (n <= m || total_rows == 0) return Eigen::MatrixXd(0, n - m + 1);
  // Square-root marginalisation: a QR of A_m rotates the rows so that the last ones no
  // longer see the leaving blocks; they are the prior on the kept ones. No Hessian is
  // formed, so the condition number is not squared (tight process noise next to weak
  // marginals would otherwise cost ~1e-7 relative per slide).
  Eigen::MatrixXd tail(total_rows, n - m + 1);
  tail << A.rightCols(n - m), r;
  if (m > 0) {
    const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(A.leftCols(m));
    const int rank = static_cast<int>(qr.rank());
    tail = (qr.householderQ().transpose() * tail).bottomRows(total_rows - rank).eval();
  }
  // Compress to at most n - m rows (plus a constant) with a second QR.
  if (tail.rows() > n - m) {
    const Eigen::HouseholderQR<Eigen::MatrixXd> qr2(tail.leftCols(n - m));
    tail = (qr2.householderQ().transpose() * tail).topRows(n - m).eval();
  }
  return tail;
}

}  // namespace vif::window
