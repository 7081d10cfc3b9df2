#include "vif/core/camera.h"

#include <Eigen/LU>

namespace vif {

bool Undistort(const CameraIntrinsics& cam, const Eigen::Vector2d& uv, Eigen::Vector2d* n, Eigen::Matrix2d* d_n_d_uv) {
  const Eigen::Vector2d d((uv.x() - cam.cx) / cam.fx, (uv.y() - cam.cy) / cam.fy);
  Eigen::Vector2d x = d;
  Eigen::Matrix2d J;
  bool converged = false;
  for (int it = 0; it < 20; ++it) {
    const Eigen::Vector2d r = Distort<double>(cam, x, &J) - d;
    if (r.norm() < 1e-13) {
      converged = true;
      break;
    }
    x -= J.lu().solve(r);
    if (!x.allFinite()) return false;
  }
  if (!converged) return false;
  *n = x;
  if (d_n_d_uv) {
    Distort<double>(cam, x, &J);
    const Eigen::Matrix2d d_d_d_uv = Eigen::Vector2d(1.0 / cam.fx, 1.0 / cam.fy).asDiagonal();
    *d_n_d_uv = J.inverse() * d_d_d_uv;
  }
  return true;
}

std::string ToString(Distortion d) {
  switch (d) {
    case Distortion::kNone:
      return "none";
    case Distortion::kRadTan:
      return "radtan";
    case Distortion::kEquidistant:
      return "equidistant";
  }
  return "none";
}

}  // namespace vif
