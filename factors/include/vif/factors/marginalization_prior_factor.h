#pragma once
/// \file
/// The marginalisation prior of the sliding-window smoother: a linear residual over
/// the parameter blocks that stay in the window, kept at its linearisation point
/// (first-estimate Jacobians).

#include <ceres/cost_function.h>

#include <Eigen/Core>
#include <memory>
#include <vector>

namespace vif {

/// One parameter block of a marginalisation prior and its linearisation point x̄
/// (ambient values). A vehicle state (19 numbers, tangent 18, ⊟ of state.h) or a
/// Euclidean vector (an inverse-depth feature has 6 numbers, a Euclidean point 3;
/// tangent = ambient, ⊟ = subtraction).
struct PriorBlock {
  enum class Kind { kState, kVector };
  Kind kind = Kind::kVector;
  Eigen::VectorXd x0;  ///< linearisation point, ambient layout

  /// A 19-number vehicle state block at its linearisation point.
  static PriorBlock StateBlock(const Eigen::VectorXd& x0_ambient);
  /// A Euclidean block (6 for an inverse-depth feature, 3 for a Euclidean point).
  static PriorBlock VectorBlock(const Eigen::VectorXd& x0);
  /// Number of parameters (19 for a state, the vector's size otherwise).
  int AmbientSize() const;
  /// Dimension of the block's tangent space (18 for a state, the vector's size otherwise).
  int TangentSize() const;
};

/// Options of the Hessian-to-residual conversion.
struct LinearPriorOptions {
  /// Eigenvalues (of H, or squared singular values of J) at or below
  /// threshold · λ_max are dropped as numerically zero.
  double relative_eigenvalue_threshold = 1e-12;
  /// Throw EstimatorError, instead of reporting, when the rank is below the dimension.
  bool require_full_rank = false;
};

/// A linear prior \f$ r(\delta) = r_0 + J\,\delta \f$ and how it was obtained.
struct LinearPrior {
  Eigen::MatrixXd J;                      ///< rows x dimension
  Eigen::VectorXd r0;                     ///< rows
  int dimension = 0;                      ///< tangent dimension of all blocks together
  int rank = 0;                           ///< numerical rank of \f$ J^\top J \f$ (= H)
  double max_eigenvalue = 0;              ///< λ_max of H
  double min_kept_eigenvalue = 0;         ///< smallest λ kept
  double largest_dropped_eigenvalue = 0;  ///< largest |λ| dropped (0 when full rank)
  double dropped_gradient_norm = 0;       ///< |b| outside the kept eigenspace (lost gradient)
  bool FullRank() const { return rank == dimension; }
};

/// \f[ r = r_0 + J\,[\,x_1 \boxminus \bar x_1;\ \dots;\ x_n \boxminus \bar x_n\,] \f]
/// with J and \f$ r_0 \f$ constant (first-estimate Jacobians: the linearisation point
/// \f$ \bar x_i \f$ never moves, so the prior stays consistent with the information it
/// summarises). Dimensionless (whitened) rows; one parameter block per PriorBlock.
/// \f$ \partial r/\partial\delta x_i = J_i\,\partial(x_i\boxminus\bar x_i)/\partial\delta x_i \f$
/// (\f$ J_r^{-1} \f$ on a state's rotation block, identity for vectors), the exact derivative
/// of the residual; state blocks get ambient Jacobians \f$ J_t\,\f$MinusJacobian(x).
///
/// Never silently degenerate: an empty prior (no blocks, no rows or rank 0) or a
/// non-finite one throws vif::EstimatorError; a rank-deficient one is reported in
/// prior() (rank < dimension), or throws when LinearPriorOptions::require_full_rank.
class MarginalizationPriorFactor : public ceres::CostFunction {
 public:
  /// Directly from J (rows x Σ tangent sizes) and r0; the rank is that of J's
  /// singular values against the threshold.
  MarginalizationPriorFactor(std::vector<PriorBlock> blocks, const Eigen::MatrixXd& J, const Eigen::VectorXd& r0,
                             const LinearPriorOptions& options = {});

  /// From the Hessian H and gradient b of the marginal cost
  /// \f$ \tfrac12\delta^\top H\delta + b^\top\delta \f$ (after the Schur complement), via
  /// LinearPriorFromHessian.
  static std::unique_ptr<MarginalizationPriorFactor> FromHessian(std::vector<PriorBlock> blocks,
                                                                 const Eigen::MatrixXd& H, const Eigen::VectorXd& b,
                                                                 const LinearPriorOptions& options = {});

  /// Eigen-decomposition \f$ H = V\Lambda V^\top \f$; keeps \f$ \lambda_k >
  /// t\,\lambda_{max} \f$ and returns \f$ J = \Lambda_k^{1/2} V_k^\top \f$,
  /// \f$ r_0 = \Lambda_k^{-1/2} V_k^\top b \f$, so that \f$ J^\top J = V_k\Lambda_k V_k^\top
  /// \approx H \f$ and \f$ J^\top r_0 = V_k V_k^\top b \f$ (the cost \f$ \tfrac12|r_0 + J\delta|^2
  /// \f$ equals the marginal's up to a constant). Reports the rank and what was dropped. Throws
  /// EstimatorError when H is empty, not square, not finite, not symmetric, clearly
  /// not positive semi-definite (an eigenvalue below \f$ -\sqrt{t}\,\max(\lambda_{max}, 0) \f$),
  /// of rank 0, or
  /// rank-deficient with require_full_rank.
  static LinearPrior LinearPriorFromHessian(const Eigen::MatrixXd& H, const Eigen::VectorXd& b,
                                            const LinearPriorOptions& options = {});

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

  /// J, r0 and the rank report (from H's eigenvalues when made by FromHessian).
  const LinearPrior& prior() const { return prior_; }
  /// The parameter blocks in residual-column order, with their linearisation points.
  const std::vector<PriorBlock>& blocks() const { return blocks_; }

 private:
  std::vector<PriorBlock> blocks_;
  std::vector<int> tangent_offsets_;
  LinearPrior prior_;
};

}  // namespace vif
