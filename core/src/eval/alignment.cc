#include "vif/eval/alignment.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <cmath>
#include <sstream>
#include "vif/core/error.h"

namespace vif::eval {
namespace {

void CheckSizes(const Eigen::Matrix3Xd& p_E, const Eigen::Matrix3Xd& p_G, size_t minimum, const char* what) {
  if (p_E.cols() != p_G.cols())
    throw InputError(std::string(what) + ": estimate and ground truth have " + std::to_string(p_E.cols()) + " and " +
                     std::to_string(p_G.cols()) + " points");
  if (static_cast<size_t>(p_E.cols()) < minimum)
    throw InputError(std::string(what) + " alignment needs at least " + std::to_string(minimum) +
                     " associated positions, got " + std::to_string(p_E.cols()));
}

/// RMS spread of centred points along the k-th largest principal axis (k = 0, 1, ...).
template <int Rows>
double PrincipalSpread(const Eigen::Matrix<double, Rows, Eigen::Dynamic>& centred, int k) {
  const Eigen::Matrix<double, Rows, Rows> scatter = centred * centred.transpose() / static_cast<double>(centred.cols());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, Rows, Rows>> eig(scatter, Eigen::EigenvaluesOnly);
  // Eigenvalues come in increasing order.
  const double lambda = eig.eigenvalues()(Rows - 1 - k);
  return std::sqrt(std::max(0.0, lambda));
}

/// Throws when `spread_m` is below kMinAlignmentSpreadM: the alignment's rotation (or
/// scale) would then be fixed by noise, and every metric after it would be wrong.
void CheckSpread(double spread_m, const char* which, const char* what, const char* directions) {
  if (spread_m >= kMinAlignmentSpreadM) return;
  std::ostringstream os;
  os << what << " alignment is degenerate: the " << which << " positions spread only " << spread_m << " m (RMS) "
     << directions << ", and at least " << kMinAlignmentSpreadM
     << " m is needed to fix the alignment; use --align none, or a longer stretch of motion";
  throw InputError(os.str());
}

}  // namespace

std::string ToString(AlignmentMode mode) {
  switch (mode) {
    case AlignmentMode::kNone:
      return "none";
    case AlignmentMode::kSe3:
      return "se3";
    case AlignmentMode::kSim3:
      return "sim3";
    case AlignmentMode::kPosYaw:
      return "posyaw";
  }
  return "unknown";
}

std::optional<AlignmentMode> ParseAlignmentMode(const std::string& text) {
  for (AlignmentMode m : {AlignmentMode::kNone, AlignmentMode::kSe3, AlignmentMode::kSim3, AlignmentMode::kPosYaw})
    if (text == ToString(m)) return m;
  return std::nullopt;
}

size_t MinimumPoints(AlignmentMode mode) {
  switch (mode) {
    case AlignmentMode::kNone:
      return 0;
    case AlignmentMode::kSe3:
    case AlignmentMode::kSim3:
      return 3;
    case AlignmentMode::kPosYaw:
      return 2;
  }
  return 0;
}

TrajectoryPose Similarity3::Apply(const TrajectoryPose& pose_E) const {
  TrajectoryPose out = pose_E;
  out.p = Apply(pose_E.p);
  out.q = (Eigen::Quaterniond(R_G_E) * pose_E.q).normalized();
  return out;
}

Similarity3 AlignUmeyama(const Eigen::Matrix3Xd& p_E, const Eigen::Matrix3Xd& p_G, bool with_scale) {
  const char* what = with_scale ? "sim3" : "se3";
  CheckSizes(p_E, p_G, 3, what);
  const char* off_axis = "off their main axis (a rotation needs two directions)";
  CheckSpread(PrincipalSpread<3>(Eigen::Matrix3Xd(p_E.colwise() - p_E.rowwise().mean()), 1), "estimate's", what,
              off_axis);
  CheckSpread(PrincipalSpread<3>(Eigen::Matrix3Xd(p_G.colwise() - p_G.rowwise().mean()), 1), "ground truth's", what,
              off_axis);
  // Homogeneous [s R_GE, t_GE; 0, 1]: p^G = s R_GE p^E + t_GE.
  const Eigen::Matrix4d T_G_E = Eigen::umeyama(p_E, p_G, with_scale);
  const Eigen::Matrix3d sR_G_E = T_G_E.topLeftCorner<3, 3>();
  Similarity3 T;
  if (with_scale) T.scale = sR_G_E.norm() / std::sqrt(3.0);  // |s R|_F = s sqrt(3)
  T.R_G_E = with_scale ? Eigen::Matrix3d(sR_G_E / T.scale) : sR_G_E;
  T.t_G_E = T_G_E.topRightCorner<3, 1>();
  return T;
}

Similarity3 AlignPositionYaw(const Eigen::Matrix3Xd& p_E, const Eigen::Matrix3Xd& p_G) {
  CheckSizes(p_E, p_G, 2, "posyaw");
  const Eigen::Vector3d mu_E = p_E.rowwise().mean();
  const Eigen::Vector3d mu_G = p_G.rowwise().mean();
  const char* horizontal = "in the horizontal plane (the yaw needs one horizontal direction)";
  CheckSpread(PrincipalSpread<2>(Eigen::Matrix2Xd((p_E.colwise() - mu_E).topRows<2>()), 0), "estimate's", "posyaw",
              horizontal);
  CheckSpread(PrincipalSpread<2>(Eigen::Matrix2Xd((p_G.colwise() - mu_G).topRows<2>()), 0), "ground truth's", "posyaw",
              horizontal);
  double c = 0, s = 0;
  for (Eigen::Index i = 0; i < p_E.cols(); ++i) {
    const Eigen::Vector3d b = p_E.col(i) - mu_E;
    const Eigen::Vector3d a = p_G.col(i) - mu_G;
    c += a.x() * b.x() + a.y() * b.y();
    s += a.y() * b.x() - a.x() * b.y();
  }
  const double yaw = std::atan2(s, c);
  Similarity3 T;
  T.R_G_E = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.t_G_E = mu_G - T.R_G_E * mu_E;
  return T;
}

Similarity3 Align(const Eigen::Matrix3Xd& p_E, const Eigen::Matrix3Xd& p_G, AlignmentMode mode) {
  switch (mode) {
    case AlignmentMode::kSe3:
      return AlignUmeyama(p_E, p_G, false);
    case AlignmentMode::kSim3:
      return AlignUmeyama(p_E, p_G, true);
    case AlignmentMode::kPosYaw:
      return AlignPositionYaw(p_E, p_G);
    case AlignmentMode::kNone:
      break;
  }
  CheckSizes(p_E, p_G, 0, "none");
  return Similarity3();
}

}  // namespace vif::eval
