#pragma once
/// \file
/// Active search of one patch descriptor (paper §4): normalised cross-correlation
/// of a template patch at every integer position inside the k-σ ellipse of the
/// predicted innovation covariance S around the predicted pixel (only those positions,
/// so long thin ellipses cost their area, not their bounding box), best score, sub-pixel
/// refinement by the vertex of the paraboloid least-squares fitted to the 3x3 scores around
/// the peak (falling back to one parabola per axis, ParabolaPeak); and
/// an affine Gauss-Newton refinement of a patch's shape and position (RefineAffine).
///
/// Pixel convention (as camera.h): pixel (u, v) has its centre at integer
/// coordinates, u to the right, v down, (0, 0) the centre of the top-left pixel.
/// A patch of odd side n "at" (u, v) covers [u − n/2, u + n/2] x [v − n/2, v + n/2].
///
/// NCC of template T and image window W (both n x n, means \f$ \bar T, \bar W \f$):
/// \f$ \rho = \sum (T - \bar T)(W - \bar W) / \sqrt{\sum (T - \bar T)^2 \sum (W - \bar W)^2} \f$,
/// invariant to gain and offset of the image intensities, in [−1, 1].

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace vif::frontend {

/// The n x n patch (CV_32F) of the 8-bit gray `image` centred on `uv` (px); bilinear
/// interpolation when `uv` is fractional. Returns an empty Mat when the patch does not
/// lie entirely inside the image.
cv::Mat ExtractPatch(const cv::Mat& image, const Eigen::Vector2d& uv, int size);

/// Sub-pixel offset of the vertex of the parabola through (−1, a), (0, b), (1, c):
/// \f$ \delta = (a - c) / (2(a - 2b + c)) \f$, clamped to [−0.5, 0.5]; 0 when the three
/// points do not form a maximum (a − 2b + c ≥ 0).
double ParabolaPeak(double a, double b, double c);

/// How the search region is built and a match accepted.
struct SearchOptions {
  double sigma = 3.0;          ///< search the positions x with (x−û)ᵀ S⁻¹ (x−û) ≤ sigma²
  double max_radius_px = 40;   ///< the region is clipped to the disc |x − û| ≤ this (px)
  double min_radius_px = 1.5;  ///< positions this close to û are always searched (px)
  double min_ncc = 0.8;        ///< smallest accepted score
  /// A second peak (local maximum farther than 2 px from the best) scoring within this
  /// margin of the best makes the match ambiguous (rejected).
  double ambiguity_margin = 0.02;
};

/// Why a search found nothing, or that it did.
enum class SearchOutcome {
  kMatched,
  kBadPrediction,  ///< S not finite / not positive definite, or û not finite
  kOutOfImage,     ///< no searchable position: the template does not fit around û
  kLowScore,       ///< best score below min_ncc
  kAmbiguous,      ///< two peaks of nearly equal score
};

/// The result of one active search.
struct SearchResult {
  SearchOutcome outcome = SearchOutcome::kOutOfImage;
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();  ///< sub-pixel match (px), when matched
  double score = -1;                             ///< NCC at the best integer position
  int positions = 0;                             ///< integer positions evaluated inside the region
  bool clipped = false;                          ///< the σ ellipse was larger than max_radius_px
};

/// Searches `patch` (CV_32F, odd side) in the 8-bit gray `image` inside the region
/// described by SearchOptions around the prediction `uv_pred` with covariance `S` (px²).
SearchResult SearchPatch(const cv::Mat& image, const cv::Mat& patch, const Eigen::Vector2d& uv_pred,
                         const Eigen::Matrix2d& S, const SearchOptions& options);

/// The affine shape and position of a patch in an image (RefineAffine).
struct AffineFit {
  bool converged = false;
  Eigen::Matrix2d A = Eigen::Matrix2d::Identity();  ///< template offset -> image offset
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();     ///< image position of the template centre (px)
  double rms = 0;                                   ///< RMS photometric residual after the fit (gray levels)
  /// NCC of the template with the image warped by the fitted (A, uv), \f$ I(u + A x) \f$
  /// against \f$ T(x) \f$ (see the file comment); −1 when not converged.
  double ncc = -1;
};

/// Refines the affine warp of `patch` (CV_32F, odd side n, centre c) in the 8-bit gray
/// `image`, starting from (A0, uv0): Gauss-Newton with Levenberg damping on
/// \f$ \min_{A, u, \alpha, \beta} \sum_x \big(I(u + A x) - \alpha T(x) - \beta\big)^2 + w \|A - A_0\|_F^2 \f$
/// over the template pixels x (offsets from c, px), with bilinear I and its central-difference
/// gradient; α, β absorb gain and offset; the prior weight is \f$ w = \f$ `prior_weight`
/// \f$ \cdot \sum_x |\nabla I|^2 \f$ (keeps A determined along straight edges). With
/// `fit_shape` false, A stays A0 and only u, α, β are fitted (a translation refinement of the
/// warped template). Converged when a step moves u by less than 0.01 px and A by less than
/// 1e-3 within `iterations`, or when the last of the `iterations` steps still moved u by less
/// than 0.05 px and A by less than 5e-3 (bilinear interpolation can keep the iteration
/// dithering at that level); not converged when a warped pixel leaves the image or the
/// system is singular.
AffineFit RefineAffine(const cv::Mat& image, const cv::Mat& patch, const Eigen::Matrix2d& A0,
                       const Eigen::Vector2d& uv0, double prior_weight = 0.1, int iterations = 20,
                       bool fit_shape = true);

}  // namespace vif::frontend
