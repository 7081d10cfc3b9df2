#include "vif/factors/marginalization_prior_factor.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <string>

#include "vif/core/error.h"
#include "vif/core/state.h"

namespace vif {
namespace {

using RowMajorMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

void CheckRank(const LinearPrior& p, const LinearPriorOptions& options, const std::string& what) {
  if (p.rank == 0) {
    throw EstimatorError(what + ": the marginalisation prior is empty (rank 0 of " + std::to_string(p.dimension) + ")");
  }
  if (options.require_full_rank && !p.FullRank()) {
    throw EstimatorError(what + ": the marginalisation prior is rank-deficient (rank " + std::to_string(p.rank) +
                         " of " + std::to_string(p.dimension) + ")");
  }
}

/// The rank report of H from its ascending eigenvalues: λ_max, the rank (λ above
/// relative_threshold · λ_max and > 0), the smallest kept and the largest dropped |λ|.
void ReportRank(const Eigen::VectorXd& lambda, double relative_threshold, LinearPrior* p) {
  const Eigen::Index n = lambda.size();
  p->max_eigenvalue = std::max(lambda[n - 1], 0.0);
  const double threshold = relative_threshold * p->max_eigenvalue;
  Eigen::Index first_kept = n;
  while (first_kept > 0 && lambda[first_kept - 1] > threshold && lambda[first_kept - 1] > 0) --first_kept;
  p->rank = static_cast<int>(n - first_kept);
  p->min_kept_eigenvalue = first_kept < n ? lambda[first_kept] : 0.0;
  p->largest_dropped_eigenvalue = first_kept > 0 ? lambda.head(first_kept).cwiseAbs().maxCoeff() : 0.0;
}

}  // namespace

PriorBlock PriorBlock::StateBlock(const Eigen::VectorXd& x0_ambient) {
  if (x0_ambient.size() != Ambient::kDim) {
    throw EstimatorError("PriorBlock: a state block has 19 numbers, got " + std::to_string(x0_ambient.size()));
  }
  return PriorBlock{Kind::kState, x0_ambient};
}

PriorBlock PriorBlock::VectorBlock(const Eigen::VectorXd& x0) {
  if (x0.size() < 1) throw EstimatorError("PriorBlock: an empty vector block");
  return PriorBlock{Kind::kVector, x0};
}

int PriorBlock::AmbientSize() const { return static_cast<int>(x0.size()); }

int PriorBlock::TangentSize() const { return kind == Kind::kState ? Tangent::kDim : static_cast<int>(x0.size()); }

LinearPrior MarginalizationPriorFactor::LinearPriorFromHessian(const Eigen::MatrixXd& H, const Eigen::VectorXd& b,
                                                               const LinearPriorOptions& options) {
  const std::string what = "marginalisation prior from (H, b)";
  const Eigen::Index n = H.rows();
  if (n == 0) throw EstimatorError(what + ": the marginalisation prior is empty (no variables)");
  if (H.cols() != n || b.size() != n) {
    throw EstimatorError(what + ": H is " + std::to_string(H.rows()) + "x" + std::to_string(H.cols()) + " and b has " +
                         std::to_string(b.size()) + " entries");
  }
  if (!H.allFinite() || !b.allFinite()) throw EstimatorError(what + ": H or b is not finite");
  const double scale = H.cwiseAbs().maxCoeff();
  if ((H - H.transpose()).cwiseAbs().maxCoeff() > 1e-9 * scale) {
    throw EstimatorError(what + ": H is not symmetric");
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(0.5 * (H + H.transpose()));
  if (eig.info() != Eigen::Success) throw EstimatorError(what + ": eigen-decomposition failed");
  const Eigen::VectorXd& lambda = eig.eigenvalues();  // ascending
  LinearPrior p;
  p.dimension = static_cast<int>(n);
  const double t = options.relative_eigenvalue_threshold;
  if (lambda[0] < -std::sqrt(t) * std::max(lambda[n - 1], 0.0)) {
    throw EstimatorError(what + ": H is not positive semi-definite (smallest eigenvalue " + std::to_string(lambda[0]) +
                         ", largest " + std::to_string(lambda[n - 1]) + ")");
  }
  ReportRank(lambda, t, &p);
  CheckRank(p, options, what);
  const Eigen::MatrixXd V = eig.eigenvectors().rightCols(p.rank);
  const Eigen::VectorXd s = lambda.tail(p.rank).cwiseSqrt();
  const Eigen::VectorXd Vt_b = V.transpose() * b;
  p.J = s.asDiagonal() * V.transpose();
  p.r0 = Vt_b.cwiseQuotient(s);
  p.dropped_gradient_norm = (b - V * Vt_b).norm();
  return p;
}

std::unique_ptr<MarginalizationPriorFactor> MarginalizationPriorFactor::FromHessian(std::vector<PriorBlock> blocks,
                                                                                    const Eigen::MatrixXd& H,
                                                                                    const Eigen::VectorXd& b,
                                                                                    const LinearPriorOptions& options) {
  const LinearPrior p = LinearPriorFromHessian(H, b, options);
  auto factor = std::make_unique<MarginalizationPriorFactor>(std::move(blocks), p.J, p.r0, options);
  factor->prior_ = p;  // the eigenvalue report of H (its rank counts the dropped directions)
  return factor;
}

MarginalizationPriorFactor::MarginalizationPriorFactor(std::vector<PriorBlock> blocks, const Eigen::MatrixXd& J,
                                                       const Eigen::VectorXd& r0, const LinearPriorOptions& options)
    : blocks_(std::move(blocks)) {
  const std::string what = "MarginalizationPriorFactor";
  if (blocks_.empty()) throw EstimatorError(what + ": the marginalisation prior is empty (no blocks)");
  int dim = 0;
  for (const PriorBlock& blk : blocks_) {
    const bool ok = blk.kind == PriorBlock::Kind::kState ? blk.x0.size() == Ambient::kDim : blk.x0.size() >= 1;
    if (!ok || !blk.x0.allFinite()) {
      throw EstimatorError(what + ": block " + std::to_string(tangent_offsets_.size()) +
                           " has a bad linearisation point");
    }
    tangent_offsets_.push_back(dim);
    dim += blk.TangentSize();
  }
  if (J.rows() == 0) throw EstimatorError(what + ": the marginalisation prior is empty (no rows)");
  if (J.cols() != dim || r0.size() != J.rows()) {
    throw EstimatorError(what + ": J is " + std::to_string(J.rows()) + "x" + std::to_string(J.cols()) + " and r0 has " +
                         std::to_string(r0.size()) + " entries for blocks of tangent dimension " + std::to_string(dim));
  }
  if (!J.allFinite() || !r0.allFinite()) throw EstimatorError(what + ": J or r0 is not finite");

  // Rank from the eigenvalues of H = JᵀJ (values only: a third of the work of J's singular
  // values; their absolute error, ~dim·ε·λ_max, is far below the relative threshold).
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(dim, dim);
  H.selfadjointView<Eigen::Lower>().rankUpdate(J.transpose());
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(H, Eigen::EigenvaluesOnly);
  if (eig.info() != Eigen::Success) throw EstimatorError(what + ": eigen-decomposition failed");
  prior_.J = J;
  prior_.r0 = r0;
  prior_.dimension = dim;
  ReportRank(eig.eigenvalues(), options.relative_eigenvalue_threshold, &prior_);
  CheckRank(prior_, options, what);

  set_num_residuals(static_cast<int>(J.rows()));
  for (const PriorBlock& blk : blocks_) mutable_parameter_block_sizes()->push_back(blk.AmbientSize());
}

bool MarginalizationPriorFactor::Evaluate(double const* const* parameters, double* residuals,
                                          double** jacobians) const {
  const Eigen::Index m = prior_.J.rows();
  Eigen::VectorXd delta(prior_.dimension);
  for (size_t i = 0; i < blocks_.size(); ++i) {
    const PriorBlock& blk = blocks_[i];
    const int off = tangent_offsets_[i];
    if (blk.kind == PriorBlock::Kind::kState) {
      delta.segment<Tangent::kDim>(off) = State::FromAmbient(parameters[i]).Minus(State::FromAmbient(blk.x0.data()));
    } else {
      delta.segment(off, blk.TangentSize()) =
          Eigen::Map<const Eigen::VectorXd>(parameters[i], blk.AmbientSize()) - blk.x0;
    }
  }
  Eigen::Map<Eigen::VectorXd> r(residuals, m);
  r = prior_.r0 + prior_.J * delta;
  if (!jacobians) return true;
  for (size_t i = 0; i < blocks_.size(); ++i) {
    if (!jacobians[i]) continue;
    const PriorBlock& blk = blocks_[i];
    const int off = tangent_offsets_[i];
    Eigen::Map<RowMajorMatrix> d_r_d_x(jacobians[i], m, blk.AmbientSize());
    if (blk.kind == PriorBlock::Kind::kState) {
      const State x = State::FromAmbient(parameters[i]);
      TangentMatrix d_delta_d_x;
      MinusWithJacobians(x, State::FromAmbient(blk.x0.data()), &d_delta_d_x, nullptr);
      d_r_d_x = prior_.J.middleCols<Tangent::kDim>(off) * d_delta_d_x * MinusJacobian(x);
    } else {
      d_r_d_x = prior_.J.middleCols(off, blk.TangentSize());
    }
  }
  return true;
}

}  // namespace vif
