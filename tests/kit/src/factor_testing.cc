#include "vif/testing/factor_testing.h"

#include <ceres/gradient_checker.h>
#include <ceres/numeric_diff_options.h>

#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>

#include "vif/factors/state_manifold.h"
#include "vif/testing/numerical_derivative.h"

namespace vif::testing {
namespace {

using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

/// The cost function with its residual rows mixed by a fixed random orthogonal U.
class RowMixed : public ceres::CostFunction {
 public:
  RowMixed(const ceres::CostFunction& inner, unsigned seed) : inner_(inner) {
    set_num_residuals(inner.num_residuals());
    *mutable_parameter_block_sizes() = inner.parameter_block_sizes();
    std::mt19937 rng(seed);
    std::normal_distribution<double> n(0, 1);
    Eigen::MatrixXd A(num_residuals(), num_residuals());
    for (int i = 0; i < A.size(); ++i) A.data()[i] = n(rng);
    U_ = Eigen::HouseholderQR<Eigen::MatrixXd>(A).householderQ();
  }

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const int m = num_residuals();
    const size_t nb = parameter_block_sizes().size();
    Eigen::VectorXd r(m);
    std::vector<RowMajor> J(nb);
    std::vector<double*> jp(nb, nullptr);
    for (size_t i = 0; i < nb; ++i) {
      if (jacobians && jacobians[i]) {
        J[i].resize(m, parameter_block_sizes()[i]);
        jp[i] = J[i].data();
      }
    }
    if (!inner_.Evaluate(parameters, r.data(), jacobians ? jp.data() : nullptr)) return false;
    Eigen::Map<Eigen::VectorXd>(residuals, m) = U_ * r;
    for (size_t i = 0; i < nb; ++i) {
      if (jp[i]) Eigen::Map<RowMajor>(jacobians[i], m, parameter_block_sizes()[i]) = U_ * J[i];
    }
    return true;
  }

 private:
  const ceres::CostFunction& inner_;
  Eigen::MatrixXd U_;
};

const ceres::Manifold* SharedStateManifold() {
  static const StateManifold manifold;
  return &manifold;
}

}  // namespace

void FactorBlocks::AddState(const State& x, const ceres::Manifold* manifold) {
  values.push_back(x.ToAmbient());
  manifolds.push_back(manifold ? manifold : SharedStateManifold());
}

void FactorBlocks::AddVector(const Eigen::VectorXd& v) {
  values.push_back(v);
  manifolds.push_back(nullptr);
}

std::vector<const double*> FactorBlocks::Pointers() const {
  std::vector<const double*> p;
  for (const auto& v : values) p.push_back(v.data());
  return p;
}

int FactorBlocks::TangentSize(size_t i) const {
  return manifolds[i] ? manifolds[i]->TangentSize() : static_cast<int>(values[i].size());
}

Eigen::VectorXd EvaluateResidual(const ceres::CostFunction& f, const FactorBlocks& b) {
  Eigen::VectorXd r(f.num_residuals());
  const std::vector<const double*> p = b.Pointers();
  if (!f.Evaluate(p.data(), r.data(), nullptr)) return {};
  return r;
}

std::vector<Eigen::MatrixXd> TangentJacobians(const ceres::CostFunction& f, const FactorBlocks& b) {
  const int m = f.num_residuals();
  std::vector<RowMajor> ambient;
  std::vector<double*> jac;
  for (const auto& v : b.values) ambient.emplace_back(m, v.size());
  for (auto& a : ambient) jac.push_back(a.data());
  Eigen::VectorXd r(m);
  const std::vector<const double*> p = b.Pointers();
  if (!f.Evaluate(p.data(), r.data(), jac.data())) return {};
  std::vector<Eigen::MatrixXd> out;
  for (size_t i = 0; i < b.values.size(); ++i) {
    if (!b.manifolds[i]) {
      out.emplace_back(ambient[i]);
      continue;
    }
    const ceres::Manifold& man = *b.manifolds[i];
    RowMajor plus(man.AmbientSize(), man.TangentSize());
    man.PlusJacobian(b.values[i].data(), plus.data());
    out.emplace_back(ambient[i] * plus);
  }
  return out;
}

Eigen::MatrixXd NumericTangentJacobian(const ceres::CostFunction& f, const FactorBlocks& b, size_t i, double h) {
  const auto g = [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
    FactorBlocks moved = b;
    if (b.manifolds[i]) {
      b.manifolds[i]->Plus(b.values[i].data(), d.data(), moved.values[i].data());
    } else {
      moved.values[i] += d;
    }
    return EvaluateResidual(f, moved);
  };
  return NumericJacobian(g, b.TangentSize(i), h);
}

std::string FactorJacobianCheck::Summary() const {
  std::ostringstream s;
  s << "central-difference max rel error " << central_difference_error << "; GradientChecker maximum_relative_error "
    << checker_error;
  if (structural_zeros > 0) s << " (" << structural_zeros << " structural zeros)";
  s << ", rows mixed " << mixed_checker_error;
  return s.str();
}

FactorJacobianCheck CheckFactorJacobians(const ceres::CostFunction& f, const FactorBlocks& b,
                                         double central_difference_tol, double checker_precision, double h) {
  FactorJacobianCheck c;
  std::ostringstream failures;
  const std::vector<Eigen::MatrixXd> analytic = TangentJacobians(f, b);
  if (analytic.size() != b.values.size() || EvaluateResidual(f, b).size() == 0) {
    c.failures = "Evaluate failed at the blocks' values";
    return c;
  }
  for (size_t i = 0; i < b.values.size(); ++i) {
    const JacobianComparison cmp =
        CompareJacobians(analytic[i], NumericTangentJacobian(f, b, i, h), central_difference_tol);
    c.central_difference_error = std::max(c.central_difference_error, cmp.worst);
    if (!cmp.ok) failures << "block " << i << " against central differences: " << cmp.message << "\n";
  }

  const ceres::NumericDiffOptions options;
  const std::vector<const double*> p = b.Pointers();
  const ceres::GradientChecker checker(&f, &b.manifolds, options);
  ceres::GradientChecker::ProbeResults raw;
  if (!checker.Probe(p.data(), checker_precision, &raw)) {
    if (!raw.return_value || raw.local_numeric_jacobians.size() != b.values.size()) {
      failures << "GradientChecker could not evaluate: " << raw.error_log << "\n";
    } else {
      for (size_t k = 0; k < b.values.size(); ++k) {
        const Eigen::MatrixXd& a = raw.local_jacobians[k];
        const Eigen::MatrixXd& n = raw.local_numeric_jacobians[k];
        const double zero = 1e-11 * std::max(a.cwiseAbs().maxCoeff(), n.cwiseAbs().maxCoeff());
        for (int i = 0; i < a.rows(); ++i) {
          for (int j = 0; j < a.cols(); ++j) {
            const double diff = std::abs(a(i, j) - n(i, j));
            const double mag = std::max(std::abs(a(i, j)), std::abs(n(i, j)));
            const double rel = (a(i, j) == 0 || n(i, j) == 0) ? diff : diff / mag;
            if (rel < checker_precision) continue;
            ++c.structural_zeros;
            if (!(mag <= zero)) {
              failures << "GradientChecker entry (" << k << "," << i << "," << j << ") analytic " << a(i, j)
                       << " numeric " << n(i, j) << "\n";
            }
          }
        }
      }
    }
  }
  c.checker_error = raw.maximum_relative_error;
  const RowMixed mixed(f, 7);
  const ceres::GradientChecker mixed_checker(&mixed, &b.manifolds, options);
  ceres::GradientChecker::ProbeResults mixed_results;
  if (!mixed_checker.Probe(p.data(), checker_precision, &mixed_results))
    failures << "GradientChecker on the row-mixed factor: " << mixed_results.error_log << "\n";
  c.mixed_checker_error = mixed_results.maximum_relative_error;
  c.failures = failures.str();
  c.ok = c.failures.empty();
  return c;
}

}  // namespace vif::testing
