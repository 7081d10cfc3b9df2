// Google Benchmark of the image front end: one image with 30 predicted features.
// Targets: median under 2 ms at 320x240 and under 5 ms at 752x480.
//
// Setup, outside every timed region: a simulated flight (config/ardrone_sim.yaml, and the
// same rig with EuRoC cam0 intrinsics at 752x480, 20 Hz) whose images at 2.0 s and the
// next stamp are rendered (RoomRenderer, default options). The tracker starts on the first
// image with 40 features; each timed iteration tracks the first 30 of them still in view
// into the second image, with the
// estimator's predictions replaced by the true pixels (ray-cast at first sight, projected
// at the second) and S = (2 px)² I, so that the search region is a typical one (3σ = 6 px).
//
// Benchmarks (per image size):
// - BM_PatchTrack: active search + affine refinement of 30 features, no detection;
// - BM_PatchTrackDetect: the same plus FAST detection of 10 new features;
// - BM_OrbMatch: ORB detection, description and matching of the 30 (no prior);
// - BM_BaselineBlur: a 5x5 Gaussian blur of the 752x480 image, a fixed workload to express
//   the others as machine-independent ratios (printed at the end).
//
// The whole image cycle with the EKF (target: median under 3 ms at 320x240):
// a simulated flight (config/ardrone_sim.yaml, features.min_tracked = max_in_state = 30,
// camera at imu rate / 35 so that one cycle = 35 IMU samples) is run from the ground truth
// by the EKF with a PatchTracker on images rendered in memory (RoomRenderer, default
// options), cycle by cycle as the runner does: per IMU interval Propagate(IntervalInput, Δt) and
// UpdateImu(u_{i+1}); per image PredictFeatures, the tracker, UpdateFrame. The EKF and the
// tracker (both copyable) are snapshotted before the target cycle: the first at t >= 2 s
// whose 30 features in the state are all predicted in the image. Each timed iteration
// starts from copies of the snapshots (assigned outside the manual timer); the image is
// rendered beforehand (reading a PNG is not part of the cycle).
// - BM_EkfImageCycle320: 35 IMU steps + PredictFeatures + tracker + UpdateFrame;
// - BM_EkfCycleFrontend320: the tracker's part of it alone (the EKF's predictions, real S).
// Default: 9 repetitions, aggregates only; the same flags on the command line win.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdio>
#include <map>
#include <memory>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <string>
#include <vector>

#include "vif/core/config.h"
#include "vif/ekf/ekf.h"
#include "vif/frontend/renderer.h"
#include "vif/frontend/tracker.h"
#include "vif/pipeline/runner.h"
#include "vif/sim/simulator.h"

namespace {

constexpr size_t kFeatures = 30;
constexpr int kDetected = 40;  ///< detected in the first image; the first 30 still in view are predicted
constexpr double kImageTimeS = 2.0;

/// Two consecutive rendered images of one rig and the predictions of 30 features in the second.
struct Scene {
  vif::Config config;
  cv::Mat first, second;
  int64_t t_first = 0, t_second = 0;
  std::vector<vif::FeaturePrediction> predictions;  ///< filled by Prepare for a tracker
};

Scene MakeScene(bool euroc_size) {
  Scene s;
  vif::Config c = vif::LoadConfig(std::string(VIF_SOURCE_DIR) + "/config/ardrone_sim.yaml");
  if (euroc_size) {
    vif::CameraIntrinsics& k = c.camera.intrinsics;
    k.width = 752;
    k.height = 480;
    k.fx = 458.654;
    k.fy = 457.296;
    k.cx = 367.215;
    k.cy = 248.375;
    k.k = {{-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05}};
    c.camera.rate_hz = 20;
    c.frontend.max_search_radius_px = 60;
  }
  c.sim.duration_s = kImageTimeS + 1.0;
  const vif::sim::Simulation sim = vif::sim::Simulate(c);
  s.config = sim.config;
  size_t k = 0;
  while (k + 1 < sim.log.images.size() && (sim.log.images[k].t_ns - sim.log.images[0].t_ns) * 1e-9 < kImageTimeS) ++k;
  const vif::frontend::RoomRenderer renderer(s.config.camera.intrinsics, sim.stats.room, sim.log.landmarks, {});
  s.t_first = sim.log.images[k].t_ns;
  s.t_second = sim.log.images[k + 1].t_ns;
  const auto p1 = vif::frontend::TrueCameraPose(sim.log, s.config, s.t_first);
  const auto p2 = vif::frontend::TrueCameraPose(sim.log, s.config, s.t_second);
  s.first = renderer.Render({*p1}, 1.0, 1);
  s.second = renderer.Render({*p2}, 1.0, 2);
  // The truth of every feature a fresh tracker will start with: the same detections.
  vif::frontend::PatchTracker probe(s.config, "");
  for (const auto& o : probe.ObserveImage(s.t_first, s.first, {}, kDetected)) {
    if (s.predictions.size() == kFeatures) break;
    const auto X = renderer.SurfacePoint(*p1, o.uv);
    Eigen::Vector2d uv;
    if (!X ||
        !vif::Project<double>(s.config.camera.intrinsics, Eigen::Vector3d(p2->q_W_C.conjugate() * (*X - p2->p_W_C)),
                              &uv) ||
        !s.config.camera.intrinsics.InImage(uv.x(), uv.y(), 8))
      continue;
    s.predictions.push_back({o.id, uv, 4.0 * Eigen::Matrix2d::Identity()});
  }
  return s;
}

const Scene& SceneOf(bool euroc_size) {
  static const Scene small = MakeScene(false);
  static const Scene large = MakeScene(true);
  return euroc_size ? large : small;
}

std::map<std::string, double>& Medians() {
  static std::map<std::string, double> m;
  return m;
}

void BM_PatchTrack(benchmark::State& state, bool large) {
  const Scene& s = SceneOf(large);
  vif::frontend::PatchTracker tracker(s.config, "");
  tracker.ObserveImage(s.t_first, s.first, {}, kDetected);
  int matched = 0;
  for (auto _ : state) {
    const auto out = tracker.ObserveImage(s.t_second, s.second, s.predictions, 0);
    matched = tracker.frame_stats().back().matched;
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["predicted"] = static_cast<double>(s.predictions.size());
  state.counters["matched"] = matched;
}

void BM_PatchTrackDetect(benchmark::State& state, bool large) {
  const Scene& s = SceneOf(large);
  vif::frontend::PatchTracker tracker(s.config, "");
  tracker.ObserveImage(s.t_first, s.first, {}, kDetected);
  for (auto _ : state) {
    const auto out = tracker.ObserveImage(s.t_second, s.second, s.predictions, 10);
    benchmark::DoNotOptimize(out.data());
  }
}

void BM_OrbMatch(benchmark::State& state, bool large) {
  const Scene& s = SceneOf(large);
  vif::Config c = s.config;
  c.frontend.matcher = vif::FrontendMatcher::kOrb;
  if (large) c.frontend.orb_features = 2000;  // as config/euroc.yaml
  vif::frontend::OrbMatcher orb(c, "");
  std::vector<vif::FeaturePrediction> ids;
  for (const auto& o : orb.ObserveImage(s.t_first, s.first, {}, static_cast<int>(kFeatures)))
    ids.push_back({o.id, o.uv, Eigen::Matrix2d::Identity()});
  int matched = 0;
  for (auto _ : state) {
    const auto out = orb.ObserveImage(s.t_second, s.second, ids, 0);
    matched = orb.frame_stats().back().matched;
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["predicted"] = static_cast<double>(ids.size());
  state.counters["matched"] = matched;
}

void BM_BaselineBlur(benchmark::State& state) {
  const cv::Mat& im = SceneOf(true).second;
  cv::Mat out;
  for (auto _ : state) {
    cv::GaussianBlur(im, out, cv::Size(5, 5), 1.0);
    benchmark::DoNotOptimize(out.data);
  }
}

constexpr int kImuPerFrame = 35;
constexpr double kCycleStartS = 2.0;  ///< the simulated flight hovers for 1.5 s

/// One IMU step of a cycle: Propagate(u, dt) over [t_i, t_{i+1}), then UpdateImu(u_next).
struct ImuStep {
  vif::BodyImu<double> u;
  double dt = 0;
  vif::BodyImu<double> u_next;
};

/// The target image cycle with the EKF and the snapshots it starts from.
struct CycleScene {
  vif::Config config;
  std::vector<ImuStep> imu;  ///< kImuPerFrame steps
  int64_t t_ns = 0;
  double t_s = 0;  ///< since the initial estimate (s)
  cv::Mat image;
  std::optional<vif::Ekf> ekf_start;      ///< before the IMU steps
  std::optional<vif::Ekf> ekf_after_imu;  ///< after them (for the front-end-only benchmark)
  std::optional<vif::frontend::PatchTracker> tracker_start;
  std::vector<vif::FeaturePrediction> predictions;  ///< the EKF's, after the IMU steps
  vif::FrameReport report;                          ///< what the cycle did when the scene was built
  int matched = 0, detected = 0;
  std::string problem;  ///< why there is no scene (empty when fine)
};

void RunImuSteps(vif::Ekf& ekf, const std::vector<ImuStep>& steps) {
  for (const ImuStep& s : steps) {
    ekf.Propagate(s.u, s.dt);
    ekf.UpdateImu(s.u_next);
  }
}

/// One image cycle after the IMU steps, as the runner does it; returns the frame report.
vif::FrameReport FrameUpdate(vif::Ekf& ekf, vif::frontend::PatchTracker& tracker, const vif::Config& config,
                             int64_t t_ns, const cv::Mat& image) {
  const std::vector<vif::FeaturePrediction> predictions = ekf.PredictFeatures();
  const int wanted = std::max(0, config.features.min_tracked - static_cast<int>(predictions.size()));
  return ekf.UpdateFrame(t_ns, tracker.ObserveImage(t_ns, image, predictions, wanted));
}

CycleScene MakeCycleScene() {
  CycleScene s;
  vif::Config c = vif::LoadConfig(std::string(VIF_SOURCE_DIR) + "/config/ardrone_sim.yaml");
  c.features.min_tracked = static_cast<int>(kFeatures);
  c.features.max_in_state = static_cast<int>(kFeatures);
  c.camera.rate_hz = c.imu.rate_hz / kImuPerFrame;
  c.sim.duration_s = 8.0;
  const vif::sim::Simulation sim = vif::sim::Simulate(c);
  s.config = sim.config;
  const vif::FlightLog& log = sim.log;
  const vif::frontend::RoomRenderer renderer(s.config.camera.intrinsics, sim.stats.room, sim.log.landmarks, {});
  const auto render = [&](size_t k) {
    const auto pose = vif::frontend::TrueCameraPose(log, s.config, log.images[k].t_ns);
    return renderer.Render({*pose}, 1.0, k + 1);
  };
  const vif::StateEstimate x0 = vif::InitialEstimate(log, s.config, true);
  vif::Ekf ekf(s.config);
  ekf.Initialize(x0.t_ns, x0.x, x0.P);
  vif::frontend::PatchTracker tracker(s.config, "");
  const Eigen::Matrix3d R_B_I = s.config.imu.q_B_I.normalized().toRotationMatrix();
  size_t i = 0, k = 0;
  while (i < log.imu.size() && log.imu[i].t_ns < x0.t_ns) ++i;
  while (k < log.images.size() && log.images[k].t_ns <= x0.t_ns) ++k;
  for (; k < log.images.size(); ++k) {
    std::vector<ImuStep> steps;
    for (; i + 1 < log.imu.size() && log.imu[i].t_ns < log.images[k].t_ns; ++i)
      steps.push_back({IntervalInput(log.imu[i], log.imu[i + 1], R_B_I), (log.imu[i + 1].t_ns - log.imu[i].t_ns) * 1e-9,
                       ToBody(log.imu[i + 1], R_B_I)});
    if (i >= log.imu.size() || log.imu[i].t_ns != log.images[k].t_ns) {
      s.problem = "an image is not at an IMU stamp";
      return s;
    }
    const cv::Mat image = render(k);
    const int64_t t = log.images[k].t_ns;
    const bool in_flight = (t - x0.t_ns) * 1e-9 >= kCycleStartS;
    if (in_flight && steps.size() == static_cast<size_t>(kImuPerFrame) && ekf.features().size() == kFeatures) {
      vif::Ekf after = ekf;
      RunImuSteps(after, steps);
      const std::vector<vif::FeaturePrediction> predictions = after.PredictFeatures();
      if (predictions.size() == kFeatures) {
        s.imu = steps;
        s.t_ns = t;
        s.t_s = (t - x0.t_ns) * 1e-9;
        s.image = image;
        s.ekf_start.emplace(ekf);
        s.ekf_after_imu.emplace(after);
        s.tracker_start.emplace(tracker);
        s.predictions = predictions;
        vif::frontend::PatchTracker probe = tracker;
        s.report = FrameUpdate(after, probe, s.config, t, image);
        s.matched = probe.frame_stats().back().matched;
        s.detected = probe.frame_stats().back().detected;
        return s;
      }
    }
    RunImuSteps(ekf, steps);
    FrameUpdate(ekf, tracker, s.config, t, image);
  }
  s.problem = "no cycle in flight with all 30 features of the state predicted in the image";
  return s;
}

const CycleScene& TheCycleScene() {
  static const CycleScene scene = MakeCycleScene();
  return scene;
}

/// Runs `body` on fresh copies of the snapshots per iteration, timing only `body` (manual
/// time); the copies are assigned into long-lived objects so their storage is reused as in
/// a real run (see bench_ekf.cc).
template <typename Body>
void TimeOnCopies(benchmark::State& state, const vif::Ekf& ekf_start, Body body) {
  const CycleScene& s = TheCycleScene();
  vif::Ekf ekf = ekf_start;
  vif::frontend::PatchTracker tracker = *s.tracker_start;
  for (auto _ : state) {
    ekf = ekf_start;
    tracker = *s.tracker_start;
    const auto t0 = std::chrono::steady_clock::now();
    body(ekf, tracker);
    state.SetIterationTime(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
}

void BM_EkfImageCycle320(benchmark::State& state) {
  const CycleScene& s = TheCycleScene();
  TimeOnCopies(state, *s.ekf_start, [&](vif::Ekf& ekf, vif::frontend::PatchTracker& tracker) {
    RunImuSteps(ekf, s.imu);
    benchmark::DoNotOptimize(FrameUpdate(ekf, tracker, s.config, s.t_ns, s.image));
  });
}

void BM_EkfCycleFrontend320(benchmark::State& state) {
  const CycleScene& s = TheCycleScene();
  TimeOnCopies(state, *s.ekf_after_imu, [&](vif::Ekf&, vif::frontend::PatchTracker& tracker) {
    const auto out = tracker.ObserveImage(s.t_ns, s.image, s.predictions, 0);
    benchmark::DoNotOptimize(out.data());
  });
}

/// Keeps the median of every benchmark for the ratio table.
class MedianCollector : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs)
      if (r.run_type == Run::RT_Aggregate && r.aggregate_name == "median")
        Medians()[r.run_name.function_name] = r.GetAdjustedRealTime();
      else if (r.run_type == Run::RT_Iteration && r.repetitions <= 1)
        Medians()[r.run_name.function_name] = r.GetAdjustedRealTime();
    ConsoleReporter::ReportRuns(runs);
  }
};

}  // namespace

int main(int argc, char** argv) {
  std::string reps = "--benchmark_repetitions=9", aggr = "--benchmark_report_aggregates_only=true";
  std::vector<char*> args{argv[0], reps.data(), aggr.data()};
  for (int a = 1; a < argc; ++a) args.push_back(argv[a]);
  int n_args = static_cast<int>(args.size());
  benchmark::Initialize(&n_args, args.data());
  if (benchmark::ReportUnrecognizedArguments(n_args, args.data())) return 2;
  for (bool large : {false, true}) {
    const Scene& s = SceneOf(large);
    std::printf("%dx%d: %zu features predicted in the second image\n", s.config.camera.intrinsics.width,
                s.config.camera.intrinsics.height, s.predictions.size());
  }
  const CycleScene& cs = TheCycleScene();
  if (!cs.problem.empty()) {
    std::fprintf(stderr, "bench_frontend: setup of the EKF cycle failed: %s\n", cs.problem.c_str());
    return 1;
  }
  std::printf(
      "EKF image cycle at t = %.3f s: %zu IMU steps, %zu features in the state predicted, %d matched, "
      "%d used, %d new detected, %d initialised\n",
      cs.t_s, cs.imu.size(), cs.predictions.size(), cs.matched, cs.report.inliers, cs.detected, cs.report.initialised);
  std::fflush(stdout);
  for (bool large : {false, true}) {
    const std::string size = large ? "/752x480" : "/320x240";
    benchmark::RegisterBenchmark(("BM_PatchTrack" + size).c_str(), BM_PatchTrack, large)->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("BM_PatchTrackDetect" + size).c_str(), BM_PatchTrackDetect, large)
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("BM_OrbMatch" + size).c_str(), BM_OrbMatch, large)->Unit(benchmark::kMillisecond);
  }
  benchmark::RegisterBenchmark("BM_EkfImageCycle320", BM_EkfImageCycle320)
      ->UseManualTime()
      ->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark("BM_EkfCycleFrontend320", BM_EkfCycleFrontend320)
      ->UseManualTime()
      ->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark("BM_BaselineBlur", BM_BaselineBlur)->Unit(benchmark::kMillisecond);
  MedianCollector reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  const auto& m = Medians();
  const auto base = m.find("BM_BaselineBlur");
  if (base != m.end() && base->second > 0) {
    std::printf("\nmedian / baseline (5x5 blur of 752x480 = %.3f ms):\n", base->second);
    for (const auto& [name, t] : m) std::printf("  %-40s %8.3f ms  %6.1fx\n", name.c_str(), t, t / base->second);
  }
  return 0;
}
