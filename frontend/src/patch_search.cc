// Active search: NCC of a patch inside the σ ellipse of S, parabola sub-pixel peak.
#include "vif/frontend/patch_search.h"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <vector>

namespace vif::frontend {

cv::Mat ExtractPatch(const cv::Mat& image, const Eigen::Vector2d& uv, int size) {
  const int half = size / 2;
  if (!uv.allFinite() || uv.x() - half < 0 || uv.y() - half < 0 || uv.x() + half > image.cols - 1 ||
      uv.y() + half > image.rows - 1)
    return cv::Mat();
  const double fx = uv.x() - std::floor(uv.x()), fy = uv.y() - std::floor(uv.y());
  cv::Mat out;
  if (fx == 0.0 && fy == 0.0) {
    const cv::Rect r(static_cast<int>(uv.x()) - half, static_cast<int>(uv.y()) - half, size, size);
    image(r).convertTo(out, CV_32F);
    return out;
  }
  cv::getRectSubPix(image, cv::Size(size, size), cv::Point2f(static_cast<float>(uv.x()), static_cast<float>(uv.y())),
                    out, CV_32F);
  return out;
}

double ParabolaPeak(double a, double b, double c) {
  const double den = a - 2.0 * b + c;
  if (!(den < 0)) return 0.0;
  return std::clamp((a - c) / (2.0 * den), -0.5, 0.5);
}

namespace {

/// A template with its mean removed, for NCC at many positions.
struct ZeroMeanTemplate {
  int n = 0;
  std::vector<float> t;  ///< T − mean(T), row-major
  double norm = 0;       ///< |T − mean(T)|
};

ZeroMeanTemplate MakeZeroMean(const cv::Mat& patch) {
  ZeroMeanTemplate z;
  z.n = patch.rows;
  z.t.resize(static_cast<size_t>(z.n * z.n));
  double mean = 0;
  for (int j = 0; j < z.n; ++j)
    for (int i = 0; i < z.n; ++i) mean += patch.at<float>(j, i);
  mean /= z.n * z.n;
  double ss = 0;
  for (int j = 0; j < z.n; ++j)
    for (int i = 0; i < z.n; ++i) {
      const double v = patch.at<float>(j, i) - mean;
      z.t[static_cast<size_t>(j * z.n + i)] = static_cast<float>(v);
      ss += v * v;
    }
  z.norm = std::sqrt(ss);
  return z;
}

/// NCC of the template with the window centred on the integer pixel (x, y), which must
/// lie entirely inside the image; 0 for a flat window or template.
double NccAt(const cv::Mat& image, const ZeroMeanTemplate& T, int x, int y) {
  const int n = T.n, h = n / 2;
  float st = 0;
  int sw = 0, sww = 0;
  for (int j = 0; j < n; ++j) {
    const uint8_t* row = image.ptr<uint8_t>(y - h + j) + (x - h);
    const float* tr = T.t.data() + static_cast<size_t>(j * n);
    for (int i = 0; i < n; ++i) {
      const int w = row[i];
      st += tr[i] * static_cast<float>(w);
      sw += w;
      sww += w * w;
    }
  }
  const double var = static_cast<double>(sww) - static_cast<double>(sw) * sw / (n * n);
  if (var <= 1e-9 || T.norm <= 1e-9) return 0.0;
  return st / (T.norm * std::sqrt(var));
}

}  // namespace

SearchResult SearchPatch(const cv::Mat& image, const cv::Mat& patch, const Eigen::Vector2d& uv_pred,
                         const Eigen::Matrix2d& S, const SearchOptions& o) {
  SearchResult r;
  const Eigen::Matrix2d Ss = 0.5 * (S + S.transpose());
  const Eigen::LLT<Eigen::Matrix2d> llt(Ss);
  if (!uv_pred.allFinite() || !Ss.allFinite() || llt.info() != Eigen::Success || Ss.determinant() <= 0) {
    r.outcome = SearchOutcome::kBadPrediction;
    return r;
  }
  const Eigen::Matrix2d S_inv = Ss.inverse();
  const double k2 = o.sigma * o.sigma;
  const double r2_min = o.min_radius_px * o.min_radius_px;
  const double ex = std::max(o.sigma * std::sqrt(Ss(0, 0)), o.min_radius_px);
  const double ey = std::max(o.sigma * std::sqrt(Ss(1, 1)), o.min_radius_px);
  // The σ ellipse's semi-major axis against the clipping disc.
  const double root = std::sqrt(std::pow(Ss(0, 0) - Ss(1, 1), 2) + 4 * Ss(0, 1) * Ss(0, 1));
  const double a_major = o.sigma * std::sqrt(0.5 * (Ss.trace() + root));
  const double R = o.max_radius_px;
  const double r2_max = R * R;
  r.clipped = a_major > R;

  // Candidate centres: inside the ellipse or the minimum disc, inside the cap disc, and
  // with the whole template inside the image.
  const int half = patch.rows / 2;
  const int lo_x = half, hi_x = image.cols - 1 - half, lo_y = half, hi_y = image.rows - 1 - half;
  const int x0 = std::max(lo_x, static_cast<int>(std::ceil(uv_pred.x() - std::min(ex, R))));
  const int x1 = std::min(hi_x, static_cast<int>(std::floor(uv_pred.x() + std::min(ex, R))));
  const int y0 = std::max(lo_y, static_cast<int>(std::ceil(uv_pred.y() - std::min(ey, R))));
  const int y1 = std::min(hi_y, static_cast<int>(std::floor(uv_pred.y() + std::min(ey, R))));
  if (x0 > x1 || y0 > y1) {
    r.outcome = SearchOutcome::kOutOfImage;
    return r;
  }
  const auto inside = [&](int x, int y) {
    if (x < x0 || x > x1 || y < y0 || y > y1) return false;
    const Eigen::Vector2d d(x - uv_pred.x(), y - uv_pred.y());
    const double d2 = d.squaredNorm();
    return d2 <= r2_min || (d2 <= r2_max && d.dot(S_inv * d) <= k2);
  };
  // Scores on the region's bounding box grown by one pixel (NaN = not computed yet).
  const int gx0 = x0 - 1, gy0 = y0 - 1, gw = x1 - x0 + 3, gh = y1 - y0 + 3;
  std::vector<float> grid(static_cast<size_t>(gw * gh), std::numeric_limits<float>::quiet_NaN());
  const ZeroMeanTemplate T = MakeZeroMean(patch);
  // Score at (x, y); −2 where the template does not fit in the image.
  const auto at = [&](int x, int y) -> double {
    if (x < lo_x || x > hi_x || y < lo_y || y > hi_y) return -2.0;
    float& g = grid[static_cast<size_t>((y - gy0) * gw + (x - gx0))];
    if (std::isnan(g)) g = static_cast<float>(NccAt(image, T, x, y));
    return g;
  };
  const auto local_max = [&](int x, int y) {
    const double s = at(x, y);
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx)
        if ((dx || dy) && at(x + dx, y + dy) > s) return false;
    return true;
  };

  int bx = -1, by = -1;
  double best = -2;
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) {
      if (!inside(x, y)) continue;
      ++r.positions;
      const double s = at(x, y);
      if (s > best) {
        best = s;
        bx = x;
        by = y;
      }
    }
  if (bx < 0) {
    r.outcome = SearchOutcome::kOutOfImage;
    return r;
  }
  r.score = best;
  // The best inside the region must be a peak of the score surface, not a slope that
  // rises beyond the region's edge; and it must score high enough.
  if (best < o.min_ncc || !local_max(bx, by)) {
    r.outcome = SearchOutcome::kLowScore;
    return r;
  }
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) {
      if ((x - bx) * (x - bx) + (y - by) * (y - by) <= 4 || !inside(x, y)) continue;
      if (at(x, y) >= best - o.ambiguity_margin && local_max(x, y)) {
        r.outcome = SearchOutcome::kAmbiguous;
        return r;
      }
    }
  // Sub-pixel: the vertex of the paraboloid fitted to the 3x3 scores around the peak
  // (least squares; its cross term follows ridges that are not along the axes), else the
  // two axis parabolas; at the image edge, no refinement along that axis.
  double g[3][3];
  bool full = true;
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      g[dy + 1][dx + 1] = at(bx + dx, by + dy);
      full = full && g[dy + 1][dx + 1] > -2;
    }
  Eigen::Vector2d off = Eigen::Vector2d::Zero();
  bool done = false;
  if (full) {
    double gx = 0, gy = 0, hxx = 0, hyy = 0;
    for (int k = 0; k < 3; ++k) {
      gx += (g[k][2] - g[k][0]) / 6.0;
      gy += (g[2][k] - g[0][k]) / 6.0;
      hxx += (g[k][2] - 2 * g[k][1] + g[k][0]) / 3.0;
      hyy += (g[2][k] - 2 * g[1][k] + g[0][k]) / 3.0;
    }
    const double hxy = (g[2][2] - g[0][2] - g[2][0] + g[0][0]) / 4.0;
    const double det = hxx * hyy - hxy * hxy;
    if (hxx < 0 && det > 0) {
      off = Eigen::Vector2d(-(hyy * gx - hxy * gy) / det, -(hxx * gy - hxy * gx) / det);
      done = off.cwiseAbs().maxCoeff() <= 1.0;
    }
  }
  if (!done) {
    off.x() = (g[1][0] > -2 && g[1][2] > -2) ? ParabolaPeak(g[1][0], best, g[1][2]) : 0.0;
    off.y() = (g[0][1] > -2 && g[2][1] > -2) ? ParabolaPeak(g[0][1], best, g[2][1]) : 0.0;
  }
  r.uv = Eigen::Vector2d(bx, by) + off;
  r.outcome = SearchOutcome::kMatched;
  return r;
}

namespace {

/// Bilinear value of an 8-bit image at (x, y); false outside [0, cols−1] x [0, rows−1].
bool SampleBilinear(const cv::Mat& im, double x, double y, double* v) {
  if (!(x >= 0 && y >= 0 && x <= im.cols - 1 && y <= im.rows - 1)) return false;
  const int i = std::min(static_cast<int>(x), im.cols - 2), j = std::min(static_cast<int>(y), im.rows - 2);
  const double fx = x - i, fy = y - j;
  const uint8_t* r0 = im.ptr<uint8_t>(j);
  const uint8_t* r1 = im.ptr<uint8_t>(j + 1);
  *v = (r0[i] * (1 - fx) + r0[i + 1] * fx) * (1 - fy) + (r1[i] * (1 - fx) + r1[i + 1] * fx) * fy;
  return true;
}

/// NCC of the template `patch` with the image warped by (A, uv): \f$ I(u + A x) \f$ against
/// \f$ T(x) \f$ over the template pixels x; −1 when a warped pixel leaves the image.
double WarpedNcc(const cv::Mat& image, const cv::Mat& patch, const Eigen::Matrix2d& A, const Eigen::Vector2d& uv) {
  const int n = patch.rows, c = n / 2;
  double st = 0, si = 0, stt = 0, sii = 0, sti = 0;
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const Eigen::Vector2d w = uv + A * Eigen::Vector2d(x - c, y - c);
      double I;
      if (!SampleBilinear(image, w.x(), w.y(), &I)) return -1.0;
      const double T = patch.at<float>(y, x);
      st += T;
      si += I;
      stt += T * T;
      sii += I * I;
      sti += T * I;
    }
  const double m = n * n;
  const double vt = stt - st * st / m, vi = sii - si * si / m;
  if (vt <= 1e-9 || vi <= 1e-9) return 0.0;
  return (sti - st * si / m) / std::sqrt(vt * vi);
}

}  // namespace

AffineFit RefineAffine(const cv::Mat& image, const cv::Mat& patch, const Eigen::Matrix2d& A0,
                       const Eigen::Vector2d& uv0, double prior_weight, int iterations, bool fit_shape) {
  using Vec8 = Eigen::Matrix<double, 8, 1>;
  using Mat8 = Eigen::Matrix<double, 8, 8>;
  constexpr double kLevenberg = 1e-3;
  constexpr double kConvergedStepPx = 0.01, kConvergedStepShape = 1e-3;
  constexpr double kDitherStepPx = 0.05, kDitherStepShape = 5e-3;
  AffineFit fit;
  fit.A = A0;
  fit.uv = uv0;
  const int n = patch.rows, c = n / 2;
  double alpha = 1.0, beta = 0.0;
  // Gain and offset first, by least squares of the warped image against the template.
  {
    double st = 0, si = 0, stt = 0, sti = 0;
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        const Eigen::Vector2d w = fit.uv + fit.A * Eigen::Vector2d(x - c, y - c);
        double I;
        if (!SampleBilinear(image, w.x(), w.y(), &I)) return fit;
        const double T = patch.at<float>(y, x);
        st += T;
        si += I;
        stt += T * T;
        sti += T * I;
      }
    const double m = n * n, den = m * stt - st * st;
    if (den > 1e-9) {
      alpha = (m * sti - st * si) / den;
      beta = (si - alpha * st) / m;
    }
  }
  // The warped image on the template grid grown by one pixel: one bilinear sample per
  // pixel; gradients by central differences there (template coordinates), mapped to image
  // coordinates by the chain rule, ∇I = A⁻ᵀ ∇_x I(u + A x).
  const int m = n + 2;
  std::vector<double> V(static_cast<size_t>(m * m));
  for (int it = 0; it < iterations; ++it) {
    for (int y = 0; y < m; ++y)
      for (int x = 0; x < m; ++x) {
        const Eigen::Vector2d w = fit.uv + fit.A * Eigen::Vector2d(x - c - 1, y - c - 1);
        if (!SampleBilinear(image, w.x(), w.y(), &V[static_cast<size_t>(y * m + x)])) return fit;
      }
    const Eigen::Matrix2d A_inv_T = fit.A.inverse().transpose();
    Mat8 H = Mat8::Zero();
    Vec8 g = Vec8::Zero();
    double sse = 0;
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        const Eigen::Vector2d xo(x - c, y - c);
        const size_t k = static_cast<size_t>((y + 1) * m + (x + 1));
        const double I = V[k];
        const Eigen::Vector2d grad =
            A_inv_T * Eigen::Vector2d(0.5 * (V[k + 1] - V[k - 1]),
                                      0.5 * (V[k + static_cast<size_t>(m)] - V[k - static_cast<size_t>(m)]));
        const double gx = grad.x(), gy = grad.y();
        const double T = patch.at<float>(y, x);
        const double r = I - alpha * T - beta;
        Vec8 J;
        J << gx * xo.x(), gx * xo.y(), gy * xo.x(), gy * xo.y(), gx, gy, -T, -1.0;
        H.noalias() += J * J.transpose();
        g += J * r;
        sse += r * r;
      }
    fit.rms = std::sqrt(sse / (n * n));
    // Levenberg damping, and the prior w |A − A0|² with w = prior_weight Σ|∇I|².
    Mat8 Hd = H;
    Hd.diagonal() *= 1.0 + kLevenberg;
    const double w = prior_weight * (H(4, 4) + H(5, 5));
    const Eigen::Matrix2d dA = fit.A - A0;
    Hd.diagonal().head<4>().array() += w;
    g.head<4>() += w * Eigen::Vector4d(dA(0, 0), dA(0, 1), dA(1, 0), dA(1, 1));
    if (!fit_shape) {
      // The shape rows decoupled and pinned: their step is exactly zero.
      Hd.topRows<4>().setZero();
      Hd.leftCols<4>().setZero();
      Hd.diagonal().head<4>().setOnes();
      g.head<4>().setZero();
    }
    const Eigen::LDLT<Mat8> ldlt(Hd);
    if (ldlt.info() != Eigen::Success) return fit;
    const Vec8 d = -ldlt.solve(g);
    if (!d.allFinite()) return fit;
    fit.A(0, 0) += d[0];
    fit.A(0, 1) += d[1];
    fit.A(1, 0) += d[2];
    fit.A(1, 1) += d[3];
    fit.uv += d.segment<2>(4);
    alpha += d[6];
    beta += d[7];
    const double step_uv = d.segment<2>(4).norm(), step_A = d.head<4>().cwiseAbs().maxCoeff();
    if ((step_uv < kConvergedStepPx && step_A < kConvergedStepShape) ||
        (it + 1 == iterations && step_uv < kDitherStepPx && step_A < kDitherStepShape)) {
      fit.converged = true;
      break;
    }
  }
  if (fit.converged) fit.ncc = WarpedNcc(image, patch, fit.A, fit.uv);
  return fit;
}

}  // namespace vif::frontend
