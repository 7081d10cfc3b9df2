#pragma once
/// \file
/// 1-point RANSAC (Civera et al. 2010, "1-Point RANSAC for EKF filtering"): which of an
/// image's matched features one state explains, decided in pixels rather than by the
/// innovation covariance. The EKF runs it on every image; the smoother's window runs it
/// on the images it takes while it distrusts its innovation covariances.
///
/// The joint state is \f$ z = [x;\ y_1; \dots; y_m] \f$ (the vehicle's 18 tangent
/// coordinates, then the features' parameters) with covariance \f$ P \f$. Candidate
/// \f$ k \f$ has the observed pixel \f$ u_k \f$, the predicted pixel
/// \f$ h_k(\hat x, \hat y_k) \f$, its Jacobian \f$ H_k \f$ and
/// \f$ S_k = H_k P H_k^\top + R \f$. Its hypothesis is the update from that feature alone,
/// \f[ \delta_k = P H_k^\top S_k^{-1} \big(u_k - h_k(\hat x, \hat y_k)\big), \qquad
///     x_k = \hat x \boxplus \delta_k^{x}, \quad y_{j,k} = \hat y_j + \delta_k^{y_j}, \f]
/// and its support the candidates it predicts within the threshold \f$ \tau \f$ of their
/// observations, \f$ \{ j : \lVert h_j(x_k, y_{j,k}) - u_j \rVert^2 < \tau^2 \} \f$
/// (its own among them when it brings itself there). The consensus is the largest
/// support among the hypotheses tried; one feature's update carries the state only as
/// far as its correlations with the others say, so a state far off, or an image of
/// outliers, has no support beyond chance.

#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "vif/core/camera.h"
#include "vif/core/feature_models.h"
#include "vif/core/state.h"

namespace vif {

/// One matched feature as 1-point RANSAC sees it.
struct RansacCandidate {
  int dim = 6;  ///< 6: inverse depth [x0, y0, z0, θ, φ, ρ]; 3: Euclidean X_W in the first three entries
  Eigen::Matrix<double, 6, 1> param = Eigen::Matrix<double, 6, 1>::Zero();  ///< ŷ_k at the prediction
  Eigen::Index offset = 0;                                                  ///< first row of ŷ_k in the joint state
  Eigen::Vector2d uv_observed_px = Eigen::Vector2d::Zero();                 ///< u_k
  Eigen::Vector2d uv_predicted_px = Eigen::Vector2d::Zero();                ///< h_k(x̂, ŷ_k)
  Eigen::Matrix2d S = Eigen::Matrix2d::Identity();                          ///< H_k P H_kᵀ + R (px²)
  Eigen::Matrix<double, Eigen::Dynamic, 2> PHt;                             ///< P H_kᵀ over the joint state
};

/// The pixel of a feature (`dim`, `param` as in RansacCandidate) seen from `x`, without
/// Jacobians. False when it does not project (behind the camera, not finite).
bool PredictFeaturePixel(const State& x, const CameraExtrinsics& extrinsics, const CameraIntrinsics& camera, int dim,
                         const Eigen::Matrix<double, 6, 1>& param, Eigen::Vector2d* uv_px);

/// The consensus of `candidates` (indices into it, ascending) from the hypotheses of the
/// candidates `hypotheses`, tried in that order (the first of equally large supports
/// wins), at the predicted vehicle state `x` (x̂ above), threshold `threshold_px` (τ).
/// Empty when the consensus has fewer than `min_support` candidates.
std::vector<size_t> OnePointRansac(const State& x, const std::vector<RansacCandidate>& candidates,
                                   const std::vector<size_t>& hypotheses, const CameraExtrinsics& extrinsics,
                                   const CameraIntrinsics& camera, double threshold_px, size_t min_support);

}  // namespace vif
