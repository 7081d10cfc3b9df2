#pragma once
/// \file
/// Rendered flights: the camera images of a textured room (`vif simulate --images`).
///
/// Scene. The room is the simulator's axis-aligned box (sim::Box, W, m); its six faces
/// (floor, ceiling, x-min, x-max, y-min, y-max walls, the order of sim::GenerateLandmarks)
/// carry procedural textures made here, deterministic in RenderOptions::seed:
/// - value noise at three scales (cells of 30, 7.5 and 2 cm), low contrast;
/// - rectangles of random size (4 to 35 cm sides, log-uniform), orientation and contrast,
///   about 3 per m²: corners for FAST at several scales;
/// - at every landmark of the log a distinctive mark: a light disc (5 to 8 cm radius,
///   faded into the background at its rim) with one dark 90° sector whose apex, an
///   L-corner for FAST, is exactly the landmark. So the simulator's features0 (and the
///   noise-free `mav0/cam0/landmark_pixels.csv` written beside the images) are the truth
///   a tracker's detections can be scored against.
/// Texels are `texel_m` apart (texel centres at integer multiples from the face's lower
/// corner); a mip-map pyramid of each face is sampled trilinearly with the pixel's
/// footprint on the surface, so far and grazing surfaces do not alias.
///
/// Camera. The ray of every pixel is computed once with the core camera model
/// (vif::Undistort, camera.h): bearing \f$ [n_x, n_y, 1] \f$ in C, so projection and lens
/// distortion are exactly the estimators'. Per image the rays are rotated into W
/// (\f$ d_W = R_{WC}\, d_C \f$), intersected with the box from the optical centre
/// \f$ p_{WC} \f$, and the texture is sampled at the hit point.
///
/// Image formation: radiance (gray levels, averaged over `blur_samples` poses spread
/// over `motion_blur_s` centred on the image stamp when blurring), times the exposure
/// gain ExposureGain(t), plus N(0, noise_sigma²) noise, rounded and clamped to 8 bits.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "vif/core/camera.h"
#include "vif/core/config.h"
#include "vif/io/log_types.h"
#include "vif/sim/simulator.h"

namespace vif::frontend {

/// How images are rendered.
struct RenderOptions {
  double texel_m = 0.004;        ///< finest texel (m); grown so a face has at most 4 M texels
  double noise_sigma = 1.5;      ///< image noise σ (gray levels)
  double exposure_change = 0.0;  ///< relative amplitude of the slow gain variation, in [0, 0.9]
  double motion_blur_s = 0.0;    ///< exposure time the motion is blurred over (s); 0 = sharp
  int blur_samples = 5;          ///< poses averaged over the exposure when blurring (>= 2)
  uint64_t seed = 1;             ///< texture and noise seed
  int threads = 2;               ///< images rendered in parallel by RenderFlightImages
};

/// Exposure gain of the image at `t_s` (s since the first image):
/// \f$ g = 1 + a\,(0.6 \sin(2\pi t / 9.7\,\mathrm{s} + \varphi_1) + 0.4 \sin(2\pi t / 2.3\,\mathrm{s} + \varphi_2))
/// \f$, a = exposure_change, phases from the seed.
double ExposureGain(const RenderOptions& options, double t_s);

/// The true camera pose at `t_ns`: the log's ground truth (IMU poses, interpolated),
/// \f$ R_{WB} = R_{WI} R_{BI}^T \f$, \f$ p_{WB} = p_{WI} \f$, then sim::CameraPoseOf.
/// std::nullopt outside the ground truth.
std::optional<sim::CameraPose> TrueCameraPose(const FlightLog& log, const Config& config, int64_t t_ns);

/// The room surface point (W, m) seen at distorted pixel `uv` from `pose`: the pixel's ray
/// (vif::Undistort) from the optical centre to the first wall of `room` it meets;
/// std::nullopt when the pixel cannot be undistorted or the centre is outside the room.
std::optional<Eigen::Vector3d> RoomSurfacePoint(const CameraIntrinsics& camera, const sim::Box& room,
                                                const sim::CameraPose& pose, const Eigen::Vector2d& uv);

/// The room box of a rendered log (`room_min_W`, `room_max_W` of the `render.yaml` that
/// RenderFlightImages writes beside the images).
/// \throws InputError naming the file when it cannot be read or lacks the box.
sim::Box ReadRenderedRoom(const std::filesystem::path& render_yaml);

/// Renders images of a textured room (see the file comment).
class RoomRenderer {
 public:
  /// \throws InputError when the room is empty or a pixel ray cannot be computed for
  /// the centre of the image (a broken lens model).
  RoomRenderer(const CameraIntrinsics& camera, const sim::Box& room, const std::vector<Landmark>& landmarks,
               const RenderOptions& options);

  /// Noise-free radiance (CV_32F, gray levels, unit gain) seen from `pose`.
  cv::Mat RenderRadiance(const sim::CameraPose& pose) const;

  /// The 8-bit image: mean radiance over `poses` (one pose: sharp), times `gain`, plus
  /// noise drawn from `noise_seed`.
  cv::Mat Render(const std::vector<sim::CameraPose>& poses, double gain, uint64_t noise_seed) const;

  /// RoomSurfacePoint in this room.
  std::optional<Eigen::Vector3d> SurfacePoint(const sim::CameraPose& pose, const Eigen::Vector2d& uv) const {
    return RoomSurfacePoint(camera_, room_, pose, uv);
  }

  const CameraIntrinsics& camera() const { return camera_; }
  double texel_m() const { return texel_m_; }

 private:
  struct Face {
    int axis = 0;                 ///< fixed axis (0 x, 1 y, 2 z)
    double value = 0;             ///< its coordinate (m)
    std::vector<cv::Mat> levels;  ///< mip-map, CV_32F, level 0 finest
  };
  void BuildTextures(const std::vector<Landmark>& landmarks);
  float Sample(const Face& f, double a_m, double b_m, double footprint_m) const;
  /// Radiance of the ray d_W from p_W (0 when it leaves no hit).
  float Trace(const Eigen::Vector3d& p_W, const Eigen::Vector3d& d_W, double pixel_angle) const;

  CameraIntrinsics camera_;
  sim::Box room_;
  RenderOptions options_;
  double texel_m_ = 0;
  Face faces_[6];
  std::vector<Eigen::Vector3f> rays_C_;  ///< unit bearing per pixel (row-major); zero when invalid
  std::vector<float> pixel_angle_;       ///< angular size of each pixel (rad)
};

/// What RenderFlightImages wrote.
struct RenderSummary {
  size_t images = 0;
  double seconds = 0;  ///< wall time
  std::filesystem::path image_dir;
};

/// Renders every image of `sim.log.images` into `log_dir/mav0/cam0/data/<file>` (8-bit
/// gray PNG) for a log that WriteSimulation has written there, with the truth beside them:
/// `mav0/cam0/landmark_pixels.csv` (`#timestamp [ns],landmark_id,u [px],v [px]`: the
/// noise-free projection of every landmark in front of the camera inside the image) and
/// `mav0/cam0/render.yaml` (room box and render options). The images are an output folder
/// of kind "render" (io::OutputFolder): they go to a temporary sibling folder first, put in
/// place when all are written, and replace cam0/data only when it is absent, empty or
/// rendered before (never a recorded log's images).
/// \throws InputError when `log_dir` holds no mav0/cam0, its cam0/data is not replaceable,
/// or a file cannot be written.
RenderSummary RenderFlightImages(const sim::Simulation& sim, const std::filesystem::path& log_dir,
                                 const RenderOptions& options);

}  // namespace vif::frontend
