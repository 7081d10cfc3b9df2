#include "vif/smoother/marginal_covariance.h"

#include <ceres/crs_matrix.h>

#include <Eigen/OrderingMethods>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <set>

namespace vif {

std::optional<Eigen::MatrixXd> MarginalCovariance(ceres::Problem& problem, const std::vector<double*>& blocks,
                                                  const std::vector<double*>& targets) {
  const std::set<double*> is_target(targets.begin(), targets.end());
  std::vector<double*> order;
  for (double* p : blocks)
    if (!is_target.count(p) && !problem.IsParameterBlockConstant(p)) order.push_back(p);
  order.insert(order.end(), targets.begin(), targets.end());
  int k = 0;
  for (double* t : targets) k += problem.ParameterBlockTangentSize(t);

  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = order;
  eo.num_threads = 1;
  ceres::CRSMatrix crs;
  if (!problem.Evaluate(eo, nullptr, nullptr, nullptr, &crs)) return std::nullopt;
  const int n = crs.num_cols;
  if (k == 0 || k > n) return std::nullopt;
  const Eigen::Map<const Eigen::SparseMatrix<double, Eigen::RowMajor, int>> J_rows(
      crs.num_rows, crs.num_cols, static_cast<int>(crs.values.size()), crs.rows.data(), crs.cols.data(),
      crs.values.data());
  // Ceres' CRS holds every entry of each residual block's dense Jacobian, its structural
  // zeros too (the triangular marginalisation prior, the interval factor's zero blocks):
  // dropping them makes JᵀJ and its factorisation cheaper.
  Eigen::SparseMatrix<double> J = J_rows;
  J.prune(0.0);
  const Eigen::SparseMatrix<double> H = J.transpose() * J;

  // Elimination order: AMD for the others, then the targets in their given order.
  Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> amd;
  Eigen::AMDOrdering<int>()(H, amd);
  std::vector<int> elimination;
  elimination.reserve(n);
  for (int j = 0; j < n; ++j)
    if (amd.indices()[j] < n - k) elimination.push_back(amd.indices()[j]);
  for (int j = n - k; j < n; ++j) elimination.push_back(j);
  Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> P(n);
  for (int j = 0; j < n; ++j) P.indices()[elimination[j]] = j;
  Eigen::SparseMatrix<double> H_perm;
  H_perm = H.selfadjointView<Eigen::Lower>().twistedBy(P);

  Eigen::SimplicialLLT<Eigen::SparseMatrix<double>, Eigen::Lower, Eigen::NaturalOrdering<int>> llt(H_perm);
  if (llt.info() != Eigen::Success) return std::nullopt;
  const Eigen::SparseMatrix<double> L = llt.matrixL();
  const Eigen::MatrixXd L_tt = Eigen::MatrixXd(L.bottomRightCorner(k, k));
  const Eigen::MatrixXd L_tt_inv = L_tt.triangularView<Eigen::Lower>().solve(Eigen::MatrixXd::Identity(k, k));
  Eigen::MatrixXd cov = L_tt_inv.transpose() * L_tt_inv;
  if (!cov.allFinite()) return std::nullopt;
  return cov;
}

}  // namespace vif
