#pragma once
/// \file
/// The image front ends, both behind vif::ObservationSource (predictions in,
/// matches out), so the EKF and the smoother use them the same way and the front
/// end knows nothing about an estimator's insides.
///
/// - PatchTracker (paper §4, `frontend.matcher: patch`): FAST corners spread over a
///   grid; each feature keeps the patch around its first sight as its descriptor
///   (optionally warped by the predicted image motion); in every image it is searched
///   only inside the σ ellipse of the estimator's innovation covariance S around the
///   predicted pixel, by NCC with parabola sub-pixel refinement (patch_search.h).
/// - OrbMatcher (`frontend.matcher: orb`, the paper's "SbID" comparison): ORB keypoints
///   and descriptors in every image, matched to the descriptors of the features the
///   estimator tracks by Hamming distance with a ratio test, ignoring the predicted
///   pixels and S (no motion prior).
///
/// Both return, per image, the matches of predicted features (their ids) and, only when
/// new features are wanted, new features in grid cells holding no tracked or predicted
/// feature, strongest corners first, with ids that are never used again.
/// Pixels are distorted pixels (the estimators undistort through camera.h).

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <string>
#include <unordered_map>
#include <vector>

#include "vif/core/config.h"
#include "vif/frontend/patch_search.h"
#include "vif/pipeline/runner.h"

namespace vif::frontend {

/// What a front end did with one image.
struct FrameTrackStats {
  int64_t t_ns = 0;
  int predicted = 0;   ///< predictions received
  int known = 0;       ///< predictions of features this front end holds a descriptor of
  int matched = 0;     ///< predictions found in the image
  int clipped = 0;     ///< searches whose σ ellipse exceeded frontend.max_search_radius_px
  int low_score = 0;   ///< searches without a confirmed match: best score too low, off the region, or not confirmed
  int ambiguous = 0;   ///< searches with two peaks of nearly equal score
  int fallback = 0;    ///< matches found with the patch of the last match (warping only)
  int wanted = 0;      ///< new features asked for
  int detected = 0;    ///< new features returned
  double seconds = 0;  ///< processing time, without reading the image (s)
};

/// Reads an 8-bit gray image (a colour image is converted to gray) and checks its size
/// against `camera`. \throws InputError naming the file when it cannot be read, is not
/// 8-bit, or has the wrong size.
cv::Mat LoadGrayImage(const std::filesystem::path& file, const CameraIntrinsics& camera);

/// FAST corners (non-maximum suppressed) of `image` at `threshold`: the strongest corner of
/// each cell of a `cols` x `rows` grid that holds none of the `occupied` pixels, at least
/// `border` px from the image edge and `min_distance` px from every occupied pixel,
/// strongest first, at most `max_count`.
std::vector<cv::KeyPoint> DetectInFreeCells(const cv::Mat& image, int threshold, int cols, int rows,
                                            const std::vector<Eigen::Vector2d>& occupied, int border,
                                            double min_distance, int max_count);

/// The common part of the image front ends: reading the images and keeping statistics.
class ImageFrontend : public ObservationSource {
 public:
  /// `image_dir`: the folder the ImageStamp file names are relative to (mav0/cam0/data).
  ImageFrontend(const Config& config, std::filesystem::path image_dir);

  /// Reads the image (LoadGrayImage) and calls ObserveImage.
  std::vector<FeatureObservation> Observe(int64_t t_ns, const ImageStamp& image,
                                          const std::vector<FeaturePrediction>& predictions, int new_wanted) final;

  /// As Observe, on an image in memory (8-bit gray, the camera's size).
  std::vector<FeatureObservation> ObserveImage(int64_t t_ns, const cv::Mat& image,
                                               const std::vector<FeaturePrediction>& predictions, int new_wanted);

  /// "patch" or "orb".
  virtual std::string Name() const = 0;
  /// One entry per image seen.
  const std::vector<FrameTrackStats>& frame_stats() const { return stats_; }

 protected:
  /// The front end's work on one image; fills `stats` (except t_ns and seconds).
  virtual std::vector<FeatureObservation> Process(const cv::Mat& image,
                                                  const std::vector<FeaturePrediction>& predictions, int new_wanted,
                                                  FrameTrackStats* stats) = 0;
  /// A fresh feature id; ids are never reused.
  int64_t NewId() { return next_id_++; }

  Config config_;
  int64_t frame_ = 0;  ///< index of the image being processed

 private:
  std::filesystem::path image_dir_;
  std::vector<FrameTrackStats> stats_;
  int64_t next_id_ = 0;
};

/// The paper's front end: FAST + patch descriptor + active search (see the file comment).
///
/// With `frontend.warp_patch` (default), the first-sight patch is searched warped by the
/// feature's shape A (first-sight offsets -> current image offsets):
/// - predicted rotation: the estimator's predictions say where the features matched in
///   the previous image will be in this one; the rotation R of the weighted similarity
///   \f$ \min \sum_i w_i \| s R (x_i - \bar x) - (\hat y_i - \bar{\hat y}) \|^2 \f$,
///   \f$ w_i = 1 / (1 + \mathrm{tr}(S_i)/2) \f$, is the predicted image rotation (about the
///   optical axis; its scale s is not used, as parallax makes it unreliable), and every
///   feature's shape becomes \f$ A \leftarrow R A \f$;
/// - the search (SearchPatch) returns the best NCC peak as a candidate down to 0.2 below
///   `frontend.min_ncc` (appearance changes faster than the shape is predicted); Confirm
///   refines it on the first-sight patch (so the descriptor stays the first sight and
///   tracks do not drift): RefineAffine of shape and position, else of the position alone
///   with the shape kept; the first fit that converged within 1.5 px of the peak, with a
///   sane shape and a warped-template NCC of at least `frontend.min_ncc`, is the match
///   (and a full fit's shape is kept); else the NCC peak itself is the match when it scored
///   at least `frontend.min_ncc` (e.g. at the image edge, where the fit cannot run);
///   else there is no match;
/// - when the first-sight patch is not found, the patch around the feature's last match
///   (turned by the predicted rotation since) is searched as a fallback, and its peak is a
///   match only when a fit of the first-sight patch confirms it (never on its own score).
/// Without warping, the first-sight patch is searched as it is (NCC + parabola only).
///
/// New features: the `new_wanted` the estimator asks for, and at least enough to bring the
/// matched ones up to `features.min_tracked` (the runner asks only when fewer features
/// are predicted than that, but features predicted and not found are not tracked either).
class PatchTracker : public ImageFrontend {
 public:
  PatchTracker(const Config& config, std::filesystem::path image_dir);
  std::string Name() const override { return "patch"; }
  /// Number of features whose descriptor is held.
  size_t tracks() const { return tracks_.size(); }

 protected:
  std::vector<FeatureObservation> Process(const cv::Mat& image, const std::vector<FeaturePrediction>& predictions,
                                          int new_wanted, FrameTrackStats* stats) override;

 private:
  struct Track {
    cv::Mat patch;                                    ///< CV_32F, patch_size², at first sight: the descriptor
    cv::Mat context;                                  ///< CV_32F, (2 patch_size + 1)², at first sight (for warping)
    Eigen::Matrix2d A = Eigen::Matrix2d::Identity();  ///< shape: first-sight -> current offsets
    cv::Mat last_context;  ///< CV_32F, (2 patch_size + 1)², around the last match (fallback)
    Eigen::Matrix2d R_since_match = Eigen::Matrix2d::Identity();  ///< predicted rotation since
    Eigen::Vector2d last_uv = Eigen::Vector2d::Zero();            ///< last match (px)
    int64_t last_matched = -1;                                    ///< image index of the last match
    int64_t last_seen = 0;                                        ///< image index it was last predicted or matched
  };
  /// The first-sight patch resampled by the shape t.A (the patch itself when A ≈ I).
  cv::Mat Template(const Track& t) const;
  /// The predicted image rotation from the previous matches to the current predictions.
  Eigen::Matrix2d PredictedRotation(const std::vector<FeaturePrediction>& predictions) const;
  /// Whether the candidate `r` of track `t` is a match, and its pixel `uv` (see the class
  /// comment); `first_sight`: `r` is a peak of the first-sight patch, not the last match's.
  bool Confirm(const cv::Mat& image, const SearchResult& r, bool first_sight, Track* t, Eigen::Vector2d* uv) const;

  SearchOptions search_;
  std::unordered_map<int64_t, Track> tracks_;
};

/// The descriptor matcher without a motion prior (see the file comment).
class OrbMatcher : public ImageFrontend {
 public:
  OrbMatcher(const Config& config, std::filesystem::path image_dir);
  std::string Name() const override { return "orb"; }

 protected:
  std::vector<FeatureObservation> Process(const cv::Mat& image, const std::vector<FeaturePrediction>& predictions,
                                          int new_wanted, FrameTrackStats* stats) override;

 private:
  struct Track {
    cv::Mat descriptor;  ///< 1 x 32 CV_8U, at first sight
    int64_t last_seen = 0;
  };
  cv::Ptr<cv::ORB> orb_;
  std::unordered_map<int64_t, Track> tracks_;
};

/// The front end named by `config.frontend.matcher`.
std::unique_ptr<ImageFrontend> MakeFrontend(const Config& config, const std::filesystem::path& image_dir);

}  // namespace vif::frontend
