#include "vif/core/one_point_ransac.h"

#include <Eigen/Cholesky>

namespace vif {

bool PredictFeaturePixel(const State& x, const CameraExtrinsics& extrinsics, const CameraIntrinsics& camera, int dim,
                         const Eigen::Matrix<double, 6, 1>& param, Eigen::Vector2d* uv_px) {
  const Eigen::Vector3d h_C = dim == 6
                                  ? InverseDepthPointInCamera<double>(x, extrinsics, param)
                                  : EuclideanPointInCamera<double>(x, extrinsics, Eigen::Vector3d(param.head<3>()));
  return Project<double>(camera, h_C, uv_px) && uv_px->allFinite();
}

std::vector<size_t> OnePointRansac(const State& x, const std::vector<RansacCandidate>& candidates,
                                   const std::vector<size_t>& hypotheses, const CameraExtrinsics& extrinsics,
                                   const CameraIntrinsics& camera, double threshold_px, size_t min_support) {
  const double threshold2 = threshold_px * threshold_px;
  std::vector<size_t> best;
  for (const size_t k : hypotheses) {
    const RansacCandidate& c = candidates[k];
    const Eigen::VectorXd delta = c.PHt * c.S.ldlt().solve(c.uv_observed_px - c.uv_predicted_px);
    // The hypothesis state x ⊞ δ, evaluated feature by feature (nothing is copied).
    const State x_k = x.Plus(delta.head<Tangent::kDim>());
    std::vector<size_t> support;
    for (size_t j = 0; j < candidates.size(); ++j) {
      const RansacCandidate& m = candidates[j];
      Eigen::Matrix<double, 6, 1> param_k = m.param;
      param_k.head(m.dim) += delta.segment(m.offset, m.dim);
      Eigen::Vector2d uv;
      if (PredictFeaturePixel(x_k, extrinsics, camera, m.dim, param_k, &uv) &&
          (uv - m.uv_observed_px).squaredNorm() < threshold2)
        support.push_back(j);
    }
    if (support.size() > best.size()) best = std::move(support);
  }
  if (best.size() < min_support) best.clear();
  return best;
}

}  // namespace vif
