#pragma once
/// \file
/// Normalised estimation error squared (NEES) and its χ² bands, and seeded Monte-Carlo
/// runs of an estimator on simulated flights.

#include <Eigen/Core>
#include <functional>
#include <memory>
#include <string>
#include <utility>

#include "vif/pipeline/estimator.h"
#include "vif/testing/flight_fixture.h"

namespace vif::testing {

/// \f$ e^\top P^{-1} e \f$ (LDLT solve).
double Nees(const Eigen::VectorXd& e, const Eigen::MatrixXd& P);

/// The two-sided band that holds the mean of `runs` independent NEES values of `dof`
/// degrees of freedom with probability `probability`:
/// \f$ [\chi^2_{runs \cdot dof}(\alpha/2),\ \chi^2_{runs \cdot dof}(1 - \alpha/2)] / runs \f$.
std::pair<double, double> Chi2MeanBand(int dof, int runs, double probability = 0.95);

/// Mean NEES over seeded Monte-Carlo runs, over every output after the first `skip_s`.
struct MonteCarloNees {
  double position = 0, attitude = 0;
  double pose = 0;     ///< 6 dof: position and attitude with their cross covariance
  double vehicle = 0;  ///< 15 dof: the state without ω (not in the ground truth)
  Eigen::Matrix<double, 6, 1> block = Eigen::Matrix<double, 6, 1>::Zero();  ///< p v θ ω bg ba (ω: 0)
  int runs = 0;
  /// The 95 % band of the mean of `runs` NEES values of d dof.
  std::pair<double, double> Band(int d) const { return Chi2MeanBand(d, runs); }
  /// The figures and their bands, for a test's log; `who` names the estimator.
  std::string Report(const std::string& who) const;
};

/// Which of a run's outputs the NEES is taken of: its frames (for a smoother, the
/// fixed-lag output) or, for a smoother, the newest-state estimates as they were made.
enum class NeesOutput { kFrames, kOnline };

/// A proper Monte-Carlo run per seed 101 … 100 + runs of the fixture's flight (its seed is
/// not used): the true biases and the initial estimate's error are both draws from the
/// estimator's prior (`init.sigma_bg`, `init.sigma_ba`, the initial covariance);
/// `make` builds the estimator for a run's config.
MonteCarloNees MeanNeesOverSeeds(int runs, const FlightFixture& flight, double skip_s,
                                 const std::function<std::unique_ptr<Estimator>(const Config&)>& make,
                                 NeesOutput output = NeesOutput::kFrames);

}  // namespace vif::testing
