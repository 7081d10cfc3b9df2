#include "vif/smoother/marginal_covariance.h"

#include <ceres/crs_matrix.h>

#include <Eigen/OrderingMethods>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <algorithm>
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
  // H = JᵀJ, block by block: the rows of one residual block share their columns, so each
  // block adds GᵀG of its dense Jacobian G (a product of Eigen's sparse matrices cost as
  // much as the factorisation). Ceres' CRS holds each block's structural zeros too (the
  // triangular marginalisation prior, the interval factor's zero blocks); their products
  // are left out, so H keeps only the structure the factorisation needs.
  std::vector<Eigen::Triplet<double>> entries;
  for (int r0 = 0; r0 < crs.num_rows;) {
    const int begin = crs.rows[r0], m = crs.rows[r0 + 1] - begin;
    int r1 = r0 + 1;
    while (r1 < crs.num_rows && crs.rows[r1 + 1] - crs.rows[r1] == m &&
           std::equal(crs.cols.begin() + begin, crs.cols.begin() + begin + m, crs.cols.begin() + crs.rows[r1]))
      ++r1;
    Eigen::MatrixXd G(r1 - r0, m);
    for (int i = r0; i < r1; ++i)
      G.row(i - r0) = Eigen::Map<const Eigen::RowVectorXd>(crs.values.data() + crs.rows[i], m);
    const Eigen::MatrixXd GtG = G.transpose() * G;
    for (int b = 0; b < m; ++b)
      for (int a = 0; a < m; ++a)
        if (GtG(a, b) != 0.0) entries.emplace_back(crs.cols[begin + a], crs.cols[begin + b], GtG(a, b));
    r0 = r1;
  }
  Eigen::SparseMatrix<double> H(n, n);
  H.setFromTriplets(entries.begin(), entries.end());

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
