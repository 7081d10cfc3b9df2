// Rendered flights: procedural room textures, per-pixel rays from the core camera
// model, box intersection, trilinear mip-mapped sampling, exposure, blur and noise.
#include "vif/frontend/renderer.h"

#include <yaml-cpp/yaml.h>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>
#include <thread>

#include "vif/core/error.h"
#include "vif/io/csv.h"
#include "vif/io/output_folder.h"

namespace vif::frontend {
namespace {

namespace fs = std::filesystem;

constexpr double kTwoPi = 2.0 * M_PI;
/// Largest number of texels of one face at level 0 (bounds memory for large rooms).
constexpr double kMaxTexelsPerFace = 4.0e6;
/// Dots in the light part of each landmark mark.
constexpr int kMarkDots = 3;

/// SplitMix64 finaliser: a well-mixed 64-bit hash.
uint64_t Mix(uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

/// A hash of (key, i, j) mapped to [−1, 1].
double HashSigned(uint64_t key, int64_t i, int64_t j) {
  const uint64_t h = Mix(Mix(key ^ static_cast<uint64_t>(i)) ^ static_cast<uint64_t>(j));
  return static_cast<double>(h >> 11) * 0x1.0p-52 - 1.0;
}

/// Value noise: lattice values HashSigned at integer points, C1 (smoothstep) interpolation.
double ValueNoise(uint64_t key, double x, double y) {
  const double fx = std::floor(x), fy = std::floor(y);
  const auto i = static_cast<int64_t>(fx), j = static_cast<int64_t>(fy);
  const double sx = x - fx, sy = y - fy;
  const double wx = sx * sx * (3 - 2 * sx), wy = sy * sy * (3 - 2 * sy);
  const double a = HashSigned(key, i, j), b = HashSigned(key, i + 1, j);
  const double c = HashSigned(key, i, j + 1), d = HashSigned(key, i + 1, j + 1);
  return (a + (b - a) * wx) * (1 - wy) + (c + (d - c) * wx) * wy;
}

/// Box-filtered coverage of a half-plane whose edge is `d` (m) away, inside for d > 0,
/// over a texel of side `texel`.
double Coverage(double d, double texel) { return std::clamp(0.5 + d / texel, 0.0, 1.0); }

double Smoothstep(double e0, double e1, double x) {
  const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

/// Bilinear sample of `m` (CV_32F) at texel coordinates (x, y), clamped to the edges.
float Bilinear(const cv::Mat& m, double x, double y) {
  x = std::clamp(x, 0.0, static_cast<double>(m.cols - 1));
  y = std::clamp(y, 0.0, static_cast<double>(m.rows - 1));
  const int i = std::min(static_cast<int>(x), std::max(0, m.cols - 2));
  const int j = std::min(static_cast<int>(y), std::max(0, m.rows - 2));
  const int i1 = std::min(i + 1, m.cols - 1), j1 = std::min(j + 1, m.rows - 1);
  const float fx = static_cast<float>(x - i), fy = static_cast<float>(y - j);
  const float* r0 = m.ptr<float>(j);
  const float* r1 = m.ptr<float>(j1);
  const float top = r0[i] + (r0[i1] - r0[i]) * fx;
  const float bot = r1[i] + (r1[i1] - r1[i]) * fx;
  return top + (bot - top) * fy;
}

/// Distance along d from p to the box wall it leaves through; the wall's axis and side.
bool IntersectBox(const sim::Box& box, const Eigen::Vector3d& p, const Eigen::Vector3d& d, double* t, int* axis,
                  bool* positive) {
  *t = std::numeric_limits<double>::infinity();
  *axis = -1;
  for (int k = 0; k < 3; ++k) {
    double tk;
    if (d[k] > 1e-12)
      tk = (box.max_W[k] - p[k]) / d[k];
    else if (d[k] < -1e-12)
      tk = (box.min_W[k] - p[k]) / d[k];
    else
      continue;
    if (tk < *t) {
      *t = tk;
      *axis = k;
      *positive = d[k] > 0;
    }
  }
  return *axis >= 0 && *t > 0;
}

/// Face index of a wall in sim::GenerateLandmarks order: floor, ceiling, x-min, x-max, y-min, y-max.
int FaceIndex(int axis, bool positive) {
  const int base = axis == 2 ? 0 : axis == 0 ? 2 : 4;
  return base + (positive ? 1 : 0);
}

}  // namespace

double ExposureGain(const RenderOptions& o, double t_s) {
  const double phi1 = kTwoPi * (static_cast<double>(Mix(o.seed ^ 0x51ull) >> 11) * 0x1.0p-53);
  const double phi2 = kTwoPi * (static_cast<double>(Mix(o.seed ^ 0x52ull) >> 11) * 0x1.0p-53);
  return 1.0 +
         o.exposure_change * (0.6 * std::sin(kTwoPi * t_s / 9.7 + phi1) + 0.4 * std::sin(kTwoPi * t_s / 2.3 + phi2));
}

std::optional<sim::CameraPose> TrueCameraPose(const FlightLog& log, const Config& config, int64_t t_ns) {
  const auto g = sim::InterpolateGroundTruth(log.ground_truth, t_ns);
  if (!g) return std::nullopt;
  const Eigen::Quaterniond q_W_B = (g->q_W_I * config.imu.q_B_I.normalized().conjugate()).normalized();
  return sim::CameraPoseOf(config.camera, g->p_W_I, q_W_B);
}

RoomRenderer::RoomRenderer(const CameraIntrinsics& camera, const sim::Box& room, const std::vector<Landmark>& landmarks,
                           const RenderOptions& options)
    : camera_(camera), room_(room), options_(options) {
  const Eigen::Vector3d size = room.size();
  if (!size.allFinite() || (size.array() <= 0).any()) throw InputError("", 0, "cannot render: the room box is empty");
  if (camera.width <= 0 || camera.height <= 0) throw InputError("", 0, "cannot render: the camera has no pixels");
  Eigen::Vector2d n_centre;
  if (!Undistort(camera, Eigen::Vector2d(camera.cx, camera.cy), &n_centre))
    throw InputError("", 0, "cannot render: the lens model does not undistort the principal point");
  // One texel size for all faces, grown until the largest face fits the texel budget.
  double max_area = 0;
  for (int k = 0; k < 3; ++k) max_area = std::max(max_area, size[(k + 1) % 3] * size[(k + 2) % 3]);
  texel_m_ = std::max(options.texel_m, std::sqrt(max_area / kMaxTexelsPerFace));

  // Per-pixel unit bearings from the core camera model; pixel angle from neighbour rays.
  const int W = camera.width, H = camera.height;
  std::vector<Eigen::Vector3d> rays(static_cast<size_t>(W * H), Eigen::Vector3d::Zero());
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      Eigen::Vector2d n;
      if (Undistort(camera, Eigen::Vector2d(u, v), &n))
        rays[static_cast<size_t>(v * W + u)] = Eigen::Vector3d(n.x(), n.y(), 1.0).normalized();
    }
  rays_C_.resize(rays.size());
  pixel_angle_.assign(rays.size(), static_cast<float>(1.0 / std::max(camera.fx, camera.fy)));
  const auto ray = [&](int u, int v) -> const Eigen::Vector3d& { return rays[static_cast<size_t>(v * W + u)]; };
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      const size_t i = static_cast<size_t>(v * W + u);
      rays_C_[i] = rays[i].cast<float>();
      const int ua = std::max(0, u - 1), ub = std::min(W - 1, u + 1), va = std::max(0, v - 1),
                vb = std::min(H - 1, v + 1);
      if (rays[i].isZero() || ray(ua, v).isZero() || ray(ub, v).isZero() || ray(u, va).isZero() || ray(u, vb).isZero())
        continue;
      const Eigen::Vector3d du = (ray(ub, v) - ray(ua, v)) / std::max(1, ub - ua);
      const Eigen::Vector3d dv = (ray(u, vb) - ray(u, va)) / std::max(1, vb - va);
      pixel_angle_[i] = static_cast<float>(std::sqrt(du.cross(dv).norm()));
    }
  BuildTextures(landmarks);
}

void RoomRenderer::BuildTextures(const std::vector<Landmark>& landmarks) {
  const Eigen::Vector3d lo = room_.min_W, size = room_.size();
  const double tx = texel_m_;
  // Which face each landmark lies on: the wall it is closest to.
  std::vector<std::vector<const Landmark*>> on_face(6);
  for (const Landmark& l : landmarks) {
    int best = 0;
    double best_d = std::numeric_limits<double>::infinity();
    for (int k = 0; k < 3; ++k)
      for (bool pos : {false, true}) {
        const double d = std::abs(l.p_W[k] - (pos ? room_.max_W[k] : room_.min_W[k]));
        if (d < best_d) {
          best_d = d;
          best = FaceIndex(k, pos);
        }
      }
    on_face[static_cast<size_t>(best)].push_back(&l);
  }
  const int axis_of[6] = {2, 2, 0, 0, 1, 1};
  for (int f = 0; f < 6; ++f) {
    Face& face = faces_[f];
    face.axis = axis_of[f];
    face.value = (f % 2) ? room_.max_W[face.axis] : room_.min_W[face.axis];
    const int a = (face.axis + 1) % 3, b = (face.axis + 2) % 3;
    const int W = static_cast<int>(std::ceil(size[a] / tx)) + 1, H = static_cast<int>(std::ceil(size[b] / tx)) + 1;
    cv::Mat tex(H, W, CV_32F);
    const uint64_t key = Mix(options_.seed * 0x100000001b3ull + static_cast<uint64_t>(f));
    // Value noise at three scales around mid gray.
    const double cells[3] = {0.30, 0.075, 0.02}, amps[3] = {22.0, 10.0, 5.0};
    for (int j = 0; j < H; ++j) {
      float* row = tex.ptr<float>(j);
      for (int i = 0; i < W; ++i) {
        double v = 128.0;
        for (int o = 0; o < 3; ++o)
          v += amps[o] * ValueNoise(Mix(key + static_cast<uint64_t>(o)), i * tx / cells[o], j * tx / cells[o]);
        row[i] = static_cast<float>(v);
      }
    }
    std::mt19937_64 rng(Mix(key ^ 0xabcdefull));
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    // Rectangles at several scales: random centre, log-uniform sides, angle, contrast.
    const auto n_rect = static_cast<int>(std::llround(3.0 * size[a] * size[b]));
    for (int r = 0; r < n_rect; ++r) {
      const double ca = unit(rng) * size[a], cb = unit(rng) * size[b];
      const double hw = 0.5 * 0.04 * std::pow(0.35 / 0.04, unit(rng));
      const double hh = 0.5 * 0.04 * std::pow(0.35 / 0.04, unit(rng));
      const double ang = unit(rng) * M_PI;
      const double contrast = (unit(rng) < 0.5 ? -1.0 : 1.0) * (25.0 + 35.0 * unit(rng));
      const double c = std::cos(ang), s = std::sin(ang);
      const double reach = std::hypot(hw, hh) + tx;
      const int i0 = std::max(0, static_cast<int>((ca - reach) / tx)),
                i1 = std::min(W - 1, static_cast<int>((ca + reach) / tx) + 1);
      const int j0 = std::max(0, static_cast<int>((cb - reach) / tx)),
                j1 = std::min(H - 1, static_cast<int>((cb + reach) / tx) + 1);
      for (int j = j0; j <= j1; ++j)
        for (int i = i0; i <= i1; ++i) {
          const double x = i * tx - ca, y = j * tx - cb;
          const double xl = c * x + s * y, yl = -s * x + c * y;
          const double cov = Coverage(hw - std::abs(xl), tx) * Coverage(hh - std::abs(yl), tx);
          if (cov > 0) tex.at<float>(j, i) += static_cast<float>(contrast * cov);
        }
    }
    // Landmark marks: light disc, one dark 90° sector with its apex at the landmark.
    for (const Landmark* l : on_face[static_cast<size_t>(f)]) {
      std::mt19937_64 lr(Mix(key ^ Mix(static_cast<uint64_t>(l->id) + 0x77ull)));
      const double R = 0.05 + 0.03 * unit(lr);
      const double th = unit(lr) * kTwoPi;
      const double light = 200.0 + 30.0 * unit(lr), dark = 25.0 + 30.0 * unit(lr);
      const Eigen::Vector2d e1(std::cos(th), std::sin(th)), e2(-std::sin(th), std::cos(th));
      // Three dots in the light part make every mark unique.
      Eigen::Vector2d dot_c[kMarkDots];
      double dot_r[kMarkDots];
      for (int k = 0; k < kMarkDots; ++k) {
        const double phi = th + M_PI * (0.6 + 1.3 * unit(lr)), rho = R * (0.35 + 0.3 * unit(lr));
        dot_c[k] = rho * Eigen::Vector2d(std::cos(phi), std::sin(phi));
        dot_r[k] = R * (0.1 + 0.08 * unit(lr));
      }
      const double la = l->p_W[a] - lo[a], lb = l->p_W[b] - lo[b];
      const int i0 = std::max(0, static_cast<int>((la - R) / tx) - 1),
                i1 = std::min(W - 1, static_cast<int>((la + R) / tx) + 1);
      const int j0 = std::max(0, static_cast<int>((lb - R) / tx) - 1),
                j1 = std::min(H - 1, static_cast<int>((lb + R) / tx) + 1);
      for (int j = j0; j <= j1; ++j)
        for (int i = i0; i <= i1; ++i) {
          const Eigen::Vector2d x(i * tx - la, j * tx - lb);
          const double w = 1.0 - Smoothstep(0.75 * R, R, x.norm());
          if (w <= 0) continue;
          double cov = Coverage(x.dot(e1), tx) * Coverage(x.dot(e2), tx);
          for (int k = 0; k < kMarkDots; ++k) cov = std::max(cov, 0.7 * Coverage(dot_r[k] - (x - dot_c[k]).norm(), tx));
          const double mark = light + (dark - light) * cov;
          float& t = tex.at<float>(j, i);
          t = static_cast<float>(t + w * (mark - t));
        }
    }
    face.levels.clear();
    face.levels.push_back(tex);
    while (face.levels.back().cols > 8 && face.levels.back().rows > 8) {
      cv::Mat next;
      cv::pyrDown(face.levels.back(), next);
      face.levels.push_back(next);
    }
  }
}

float RoomRenderer::Sample(const Face& f, double a_m, double b_m, double footprint_m) const {
  const int top = static_cast<int>(f.levels.size()) - 1;
  const double lod = footprint_m > texel_m_ ? std::min<double>(std::log2(footprint_m / texel_m_), top) : 0.0;
  const int l0 = static_cast<int>(lod);
  const double s0 = 1.0 / (texel_m_ * static_cast<double>(1 << l0));
  const float v0 = Bilinear(f.levels[static_cast<size_t>(l0)], a_m * s0, b_m * s0);
  const double frac = lod - l0;
  if (frac <= 0 || l0 + 1 > top) return v0;
  const float v1 = Bilinear(f.levels[static_cast<size_t>(l0 + 1)], a_m * s0 * 0.5, b_m * s0 * 0.5);
  return static_cast<float>(v0 + (v1 - v0) * frac);
}

float RoomRenderer::Trace(const Eigen::Vector3d& p_W, const Eigen::Vector3d& d_W, double pixel_angle) const {
  double t;
  int axis;
  bool positive;
  if (!IntersectBox(room_, p_W, d_W, &t, &axis, &positive)) return 0.0f;
  const Face& f = faces_[FaceIndex(axis, positive)];
  const int a = (axis + 1) % 3, b = (axis + 2) % 3;
  const Eigen::Vector3d hit = p_W + t * d_W;
  // Footprint: distance x pixel angle, stretched by the obliquity (geometric mean of the
  // two axes of the footprint ellipse, a compromise between blur and aliasing).
  const double cos_i = std::max(std::abs(d_W[axis]), 0.02);
  const double footprint = t * pixel_angle / std::sqrt(cos_i);
  return Sample(f, hit[a] - room_.min_W[a], hit[b] - room_.min_W[b], footprint);
}

cv::Mat RoomRenderer::RenderRadiance(const sim::CameraPose& pose) const {
  const int W = camera_.width, H = camera_.height;
  cv::Mat out(H, W, CV_32F, cv::Scalar(0));
  const Eigen::Matrix3d R_W_C = pose.q_W_C.normalized().toRotationMatrix();
  for (int v = 0; v < H; ++v) {
    float* row = out.ptr<float>(v);
    for (int u = 0; u < W; ++u) {
      const size_t i = static_cast<size_t>(v * W + u);
      const Eigen::Vector3f& r = rays_C_[i];
      if (r.isZero()) continue;
      row[u] = Trace(pose.p_W_C, R_W_C * r.cast<double>(), pixel_angle_[i]);
    }
  }
  return out;
}

cv::Mat RoomRenderer::Render(const std::vector<sim::CameraPose>& poses, double gain, uint64_t noise_seed) const {
  cv::Mat acc(camera_.height, camera_.width, CV_32F, cv::Scalar(0));
  for (const auto& p : poses) acc += RenderRadiance(p);
  if (!poses.empty()) acc *= gain / static_cast<double>(poses.size());
  if (options_.noise_sigma > 0) {
    cv::Mat noise(acc.size(), CV_32F);
    cv::RNG rng(Mix(noise_seed ^ Mix(options_.seed)));
    rng.fill(noise, cv::RNG::NORMAL, 0.0, options_.noise_sigma);
    acc += noise;
  }
  cv::Mat out;
  acc.convertTo(out, CV_8U);  // rounds and saturates to [0, 255]
  return out;
}

std::optional<Eigen::Vector3d> RoomSurfacePoint(const CameraIntrinsics& camera, const sim::Box& room,
                                                const sim::CameraPose& pose, const Eigen::Vector2d& uv) {
  Eigen::Vector2d n;
  if (!Undistort(camera, uv, &n)) return std::nullopt;
  const Eigen::Vector3d d_W = pose.q_W_C.normalized() * Eigen::Vector3d(n.x(), n.y(), 1.0).normalized();
  double t;
  int axis;
  bool positive;
  if (room.Margin(pose.p_W_C) < 0 || !IntersectBox(room, pose.p_W_C, d_W, &t, &axis, &positive)) return std::nullopt;
  return pose.p_W_C + t * d_W;
}

sim::Box ReadRenderedRoom(const fs::path& render_yaml) {
  const std::string text = io::ReadTextFile(render_yaml);
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(render_yaml.string(), e.mark.line + 1, std::string("not YAML: ") + e.msg);
  }
  const auto corner = [&](const char* key) {
    const YAML::Node v = root[key];
    if (!v || !v.IsSequence() || v.size() != 3)
      throw InputError(render_yaml.string(), 0, std::string("expected ") + key + ": [x, y, z] (m)");
    Eigen::Vector3d x;
    for (int k = 0; k < 3; ++k) {
      try {
        x[k] = v[k].as<double>();
      } catch (const YAML::Exception&) {
        throw InputError(render_yaml.string(), v[k].Mark().line + 1, std::string(key) + ": not a number");
      }
    }
    return x;
  };
  sim::Box room;
  room.min_W = corner("room_min_W");
  room.max_W = corner("room_max_W");
  if (!room.size().allFinite() || (room.size().array() <= 0).any())
    throw InputError(render_yaml.string(), 0, "the room box is empty");
  return room;
}

RenderSummary RenderFlightImages(const sim::Simulation& sim, const fs::path& log_dir, const RenderOptions& options) {
  const auto wall0 = std::chrono::steady_clock::now();
  const fs::path cam_dir = log_dir / "mav0" / "cam0";
  if (!fs::is_directory(cam_dir))
    throw InputError(cam_dir.string(), 0, "no mav0/cam0 folder to render into (write the simulation first)");
  const FlightLog& log = sim.log;
  const RoomRenderer renderer(sim.config.camera.intrinsics, sim.stats.room, log.landmarks, options);
  const int64_t t_first = log.images.empty() ? 0 : log.images.front().t_ns;
  const int64_t gt_lo = log.ground_truth.empty() ? 0 : log.ground_truth.front().t_ns;
  const int64_t gt_hi = log.ground_truth.empty() ? 0 : log.ground_truth.back().t_ns;
  const int samples = options.motion_blur_s > 0 ? std::max(2, options.blur_samples) : 1;

  // The images replace cam0/data only when it is absent, empty or rendered before.
  io::OutputFolder images(cam_dir / "data", "render", {});
  const fs::path& tmp = images.staging();
  std::exception_ptr failure;
  std::mutex failure_mutex;
  const int threads = std::max(1, options.threads);
  const auto work = [&](int worker) {
    try {
      for (size_t i = static_cast<size_t>(worker); i < log.images.size(); i += static_cast<size_t>(threads)) {
        {
          std::lock_guard<std::mutex> lock(failure_mutex);
          if (failure) return;
        }
        const ImageStamp& im = log.images[i];
        std::vector<sim::CameraPose> poses;
        for (int s = 0; s < samples; ++s) {
          const double off =
              samples == 1 ? 0.0 : (static_cast<double>(s) / (samples - 1) - 0.5) * options.motion_blur_s;
          const int64_t t = std::clamp<int64_t>(im.t_ns + static_cast<int64_t>(std::llround(off * 1e9)), gt_lo, gt_hi);
          const auto pose = TrueCameraPose(log, sim.config, t);
          if (!pose) throw InputError(im.file, 0, "no ground truth at the image stamp to render it from");
          poses.push_back(*pose);
        }
        const double gain = ExposureGain(options, (im.t_ns - t_first) * 1e-9);
        const cv::Mat img = renderer.Render(poses, gain, static_cast<uint64_t>(i));
        const fs::path file = tmp / im.file;
        if (!cv::imwrite(file.string(), img, {cv::IMWRITE_PNG_COMPRESSION, 1}))
          throw InputError(file.string(), 0, "cannot write the image");
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(failure_mutex);
      if (!failure) failure = std::current_exception();
    }
  };
  std::vector<std::thread> pool;
  for (int w = 1; w < threads; ++w) pool.emplace_back(work, w);
  work(0);
  for (auto& t : pool) t.join();
  if (failure) std::rethrow_exception(failure);

  // Truth beside the images: noise-free landmark pixels, and how the images were made.
  std::ostringstream truth;
  truth << "#timestamp [ns],landmark_id,u [px],v [px]\n";
  const CameraIntrinsics& cam = sim.config.camera.intrinsics;
  for (const ImageStamp& im : log.images) {
    const auto pose = TrueCameraPose(log, sim.config, im.t_ns);
    if (!pose) continue;
    const Eigen::Matrix3d R_C_W = pose->q_W_C.normalized().toRotationMatrix().transpose();
    for (const Landmark& l : log.landmarks) {
      Eigen::Vector2d uv;
      if (!Project<double>(cam, R_C_W * (l.p_W - pose->p_W_C), &uv) || !cam.InImage(uv.x(), uv.y())) continue;
      truth << im.t_ns << "," << l.id << "," << io::FormatDouble(uv.x()) << "," << io::FormatDouble(uv.y()) << "\n";
    }
  }
  std::ostringstream yaml;
  const auto vec = [](const Eigen::Vector3d& v) {
    return "[" + io::FormatDouble(v.x()) + ", " + io::FormatDouble(v.y()) + ", " + io::FormatDouble(v.z()) + "]";
  };
  yaml << "# vif rendered images: the room box (W, m) and the render options\n"
       << "room_min_W: " << vec(sim.stats.room.min_W) << "\n"
       << "room_max_W: " << vec(sim.stats.room.max_W) << "\n"
       << "texel_m: " << io::FormatDouble(renderer.texel_m()) << "\n"
       << "noise_sigma: " << io::FormatDouble(options.noise_sigma) << "\n"
       << "exposure_change: " << io::FormatDouble(options.exposure_change) << "\n"
       << "motion_blur_s: " << io::FormatDouble(options.motion_blur_s) << "\n"
       << "blur_samples: " << samples << "\n"
       << "seed: " << options.seed << "\n";
  io::WriteFileAtomic(cam_dir / "landmark_pixels.csv", truth.str());
  io::WriteFileAtomic(cam_dir / "render.yaml", yaml.str());
  images.Commit();

  RenderSummary summary;
  summary.images = log.images.size();
  summary.image_dir = cam_dir / "data";
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return summary;
}

}  // namespace vif::frontend
