#include "vision_consistency.h"

#include <Eigen/Cholesky>
#include <algorithm>

namespace vif {

VisionConsistency::VisionConsistency(double gate_chi2, double consensus_px)
    : gate_chi2_(gate_chi2), consensus_px2_(consensus_px * consensus_px) {}

void VisionConsistency::EndImage(std::vector<double> nis, bool consensus) {
  if (static_cast<int>(nis.size()) < kMinJudged) return;
  const auto mid = nis.begin() + static_cast<std::ptrdiff_t>(nis.size() / 2);
  std::nth_element(nis.begin(), mid, nis.end());
  const bool consistent = *mid <= gate_chi2_;
  if (!distrusting_) {
    inconsistent_run_ = consistent ? 0 : inconsistent_run_ + 1;
    if (inconsistent_run_ >= kImagesToDistrust) {
      distrusting_ = true;
      trusted_run_ = 0;
      ++episodes_;
    }
    return;
  }
  trusted_run_ = consistent && consensus ? trusted_run_ + 1 : 0;
  if (trusted_run_ >= kImagesToTrust) {
    distrusting_ = false;
    inconsistent_run_ = 0;
    t_ns_ = -1;
    by_id_.clear();
    P_.resize(0, 0);
  }
}

void VisionConsistency::KeepPrediction(int64_t t_ns, const State& x, Eigen::MatrixXd P,
                                       std::map<int64_t, FeatureLinearization> by_id) {
  t_ns_ = t_ns;
  x_ = x;
  P_ = std::move(P);
  by_id_ = std::move(by_id);
}

std::vector<size_t> VisionConsistency::Consensus(int64_t t_ns, const std::vector<std::pair<int64_t, Eigen::Vector2d>>& observed,
                                                 const CameraExtrinsics& extrinsics,
                                                 const CameraIntrinsics& camera) const {
  std::vector<std::pair<size_t, const FeatureLinearization*>> known;  // index into observed, its prediction
  for (size_t i = 0; i < observed.size(); ++i)
    if (const auto it = by_id_.find(observed[i].first); it != by_id_.end()) known.push_back({i, &it->second});
  std::vector<size_t> best;
  if (t_ns != t_ns_) return best;
  for (const auto& [hyp_index, hyp] : known) {
    // δ = P Hᵀ S⁻¹ ν from this feature alone (H is sparse: the vehicle and its own block).
    const Eigen::MatrixXd PHt = P_.leftCols<Tangent::kDim>() * hyp->H.leftCols<Tangent::kDim>().transpose() +
                                P_.middleCols(hyp->offset, hyp->dim) * hyp->H.rightCols(hyp->dim).transpose();
    const Eigen::VectorXd d = PHt * hyp->S.ldlt().solve(observed[hyp_index].second - hyp->uv_px);
    if (!d.allFinite()) continue;
    const State x_h = x_.Plus(d.head<Tangent::kDim>());
    std::vector<size_t> support;
    for (const auto& [j, m] : known) {
      Eigen::Matrix<double, 6, 1> y_h = m->y;
      y_h.head(m->dim) += d.segment(m->offset, m->dim);
      const Eigen::Vector3d h_C = m->dim == 6
                                      ? InverseDepthPointInCamera<double>(x_h, extrinsics, y_h)
                                      : EuclideanPointInCamera<double>(x_h, extrinsics, Eigen::Vector3d(y_h.head<3>()));
      Eigen::Vector2d uv;
      if (Project<double>(camera, h_C, &uv) && uv.allFinite() &&
          (uv - observed[j].second).squaredNorm() < consensus_px2_)
        support.push_back(j);
    }
    if (support.size() > best.size()) best = std::move(support);
  }
  if (static_cast<int>(best.size()) < kMinSupport) best.clear();
  return best;
}

}  // namespace vif
