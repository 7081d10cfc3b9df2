// Google Benchmark of the EKF's image cycle (and of the smoother's, BM_SmootherFlight20s
// below): 35 IMU samples (prediction + gyro and accel-drag update each) and one vision
// update with 30 features in the state.
// Target: median cycle < 1 ms on the development machine.
//
// Setup, outside every timed region: a simulated 8 s flight (config/ardrone_sim.yaml,
// 30 features, dense landmarks, camera at imu rate / 35 so that one frame = 35 IMU
// samples) is run once with RunEstimator. The filter is snapshotted (Ekf is copyable)
// after the first frame in flight (t >= 2 s, after the 1.5 s hover) holding 30 features,
// together with the inputs of every later cycle; replaying them on a copy must give the
// runner's estimates bit for bit. The target cycle is the first of them in which all 30
// features are used and the map is left alone (no initialisation, eviction, conversion).
//
// Each timed iteration starts from a copy of a snapshot, assigned into one long-lived
// filter outside the manual timer (BM_EkfSnapshotCopy measures that assignment).
//
// Benchmarks:
// - BM_EkfImageCycle: the target cycle; BM_EkfImuSteps35 and BM_EkfUpdateFrame: its halves.
// - BM_EkfInertialCycleNoFeatures: the same 35 IMU samples on a filter without a map.
// - BM_EkfFlightSegment: every cycle from the snapshot to the end of the flight (feature
//   initialisation, FIFO eviction and inverse-depth -> Euclidean conversion included);
//   the per-cycle distribution is printed at the end.
// - BM_SmootherFlight20s: the sliding-window smoother (default config, 30 features in its
//   state) over vif bench's flight, the built-in 20 s aggressive flight from ground truth;
//   one iteration is one run, timed by its image cycles (the IMU steps since the last image
//   and the window's update), whose distribution is printed at the end. Target:
//   median image cycle < 15 ms.
// - BM_BaselineMatmul198: a 198x198 dense product (198 = 18 + 30·6, the size of the full
//   covariance), to express the cycles as machine-independent ratios.
// Default: 9 repetitions, aggregates only; the same flags on the command line win.
#include <benchmark/benchmark.h>

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "vif/core/config.h"
#include "vif/ekf/ekf.h"
#include "vif/eval/metrics.h"
#include "vif/pipeline/runner.h"
#include "vif/sim/simulator.h"
#include "vif/smoother/smoother.h"

namespace {

using Clock = std::chrono::steady_clock;

constexpr int kImuPerFrame = 35;
constexpr int kFeatures = 30;
constexpr double kFlightStartS = 2.0;  ///< the simulated flight hovers for 1.5 s

/// One IMU step of a cycle: Propagate(u, dt) over [t_i, t_{i+1}), then UpdateImu(u_next).
struct ImuStep {
  vif::BodyImu<double> u;
  double dt = 0;
  vif::BodyImu<double> u_next;
};

/// The inputs of one image cycle.
struct Cycle {
  std::vector<ImuStep> imu;  ///< kImuPerFrame steps
  int64_t t_frame_ns = 0;
  std::vector<vif::FeatureObservation> obs;
  vif::FrameReport runner_report;  ///< what the frame did in the reference run
};

/// Everything the benchmarks replay.
struct Scenario {
  vif::Config config;
  std::optional<vif::Ekf> segment_start;     ///< after the first frame in flight (30 features)
  std::vector<Cycle> segment;                ///< every following cycle to the end of the log
  size_t target = 0;                         ///< index into `segment` of the target cycle
  std::optional<vif::Ekf> target_start;      ///< the filter before the target cycle
  std::optional<vif::Ekf> target_after_imu;  ///< ... and after its 35 IMU steps
};

/// Runs a cycle's IMU part on `ekf`.
void RunImuSteps(vif::Ekf& ekf, const std::vector<ImuStep>& steps) {
  for (const ImuStep& s : steps) {
    ekf.Propagate(s.u, s.dt);
    ekf.UpdateImu(s.u_next);
  }
}

/// Whether a cycle leaves the map alone and uses every feature.
bool IsTargetCycle(const vif::FrameReport& before, const vif::FrameReport& r) {
  return before.in_state == kFeatures && r.inliers == kFeatures && r.initialised == 0 && r.evicted == 0 &&
         r.deleted == 0 && r.converted == 0;
}

/// Builds the scenario; returns an error message (empty when fine).
std::string BuildScenario(Scenario* sc) {
  vif::Config config = vif::LoadConfig(std::string(VIF_SOURCE_DIR) + "/config/ardrone_sim.yaml");
  config.features.min_tracked = kFeatures;
  config.features.max_in_state = kFeatures;
  config.sim.landmark_density_per_m2 = 6.0;  // ~95 observations per image
  config.sim.duration_s = 8.0;
  config.camera.rate_hz = config.imu.rate_hz / kImuPerFrame;
  const vif::sim::Simulation sim = vif::sim::Simulate(config);
  sc->config = sim.config;
  const vif::FlightLog& log = sim.log;
  vif::RunOptions options;
  options.init_from_ground_truth = true;
  const int64_t t_init = vif::InitialEstimate(log, sc->config, true).t_ns;

  vif::Ekf reference(sc->config);
  const vif::RunResult full = vif::RunEstimator(reference, log, sc->config, options);
  size_t k0 = 0;
  while (k0 < full.frames.size() &&
         ((full.frames[k0].t_ns - t_init) * 1e-9 < kFlightStartS || full.reports[k0].in_state != kFeatures))
    ++k0;
  if (k0 + 1 >= full.frames.size()) return "no frame in flight with 30 features";

  // The snapshot: the same run stopped 1 µs after frame k0 (before the next IMU stamp).
  vif::Ekf ekf(sc->config);
  options.duration_s = (full.frames[k0].t_ns - t_init) * 1e-9 + 1e-6;
  vif::RunEstimator(ekf, log, sc->config, options);
  if (ekf.Current().t_ns != full.frames[k0].t_ns) return "the snapshot is not at the frame";
  sc->segment_start.emplace(ekf);

  std::map<int64_t, const std::vector<vif::FeatureObservation>*> obs_at;
  for (const auto& f : log.features) obs_at[f.t_ns] = &f.observations;
  const Eigen::Matrix3d R_B_I = sc->config.imu.q_B_I.normalized().toRotationMatrix();
  size_t i = 0;
  while (i < log.imu.size() && log.imu[i].t_ns < full.frames[k0].t_ns) ++i;
  for (size_t k = k0 + 1; k < full.frames.size() && i + kImuPerFrame < log.imu.size(); ++k) {
    Cycle c;
    for (int s = 0; s < kImuPerFrame; ++s, ++i)
      c.imu.push_back({IntervalInput(log.imu[i], log.imu[i + 1], R_B_I), (log.imu[i + 1].t_ns - log.imu[i].t_ns) * 1e-9,
                       ToBody(log.imu[i + 1], R_B_I)});
    c.t_frame_ns = full.frames[k].t_ns;
    if (log.imu[i].t_ns != c.t_frame_ns) return "a frame is not 35 IMU samples after the last";
    const auto it = obs_at.find(c.t_frame_ns);
    if (it != obs_at.end()) c.obs = *it->second;
    c.runner_report = full.reports[k];
    sc->segment.push_back(std::move(c));
  }

  // Replay: must reproduce the reference run exactly; pick the target cycle on the way.
  bool found = false;
  for (size_t c = 0; c < sc->segment.size(); ++c) {
    const Cycle& cy = sc->segment[c];
    const bool target = !found && IsTargetCycle(full.reports[k0 + c], cy.runner_report);
    if (target) sc->target_start.emplace(ekf);
    RunImuSteps(ekf, cy.imu);
    if (target) sc->target_after_imu.emplace(ekf);
    ekf.UpdateFrame(cy.t_frame_ns, cy.obs);
    const vif::StateEstimate got = ekf.Current();
    const vif::StateEstimate& want = full.frames[k0 + 1 + c];
    if (got.t_ns != want.t_ns || got.x.ToAmbient() != want.x.ToAmbient() || got.P != want.P)
      return "replaying the cycles does not reproduce the runner at frame " + std::to_string(k0 + 1 + c);
    if (target) {
      sc->target = c;
      found = true;
    }
  }
  if (!found) return "no cycle in flight uses all 30 features without touching the map";
  return "";
}

/// Runs `body` on a fresh copy of `start` per iteration; times only `body` (manual time).
/// The copy is assigned into one long-lived filter, so its storage is reused as in a real
/// run: a new filter per iteration allocates and frees the 300 kB covariance every time,
/// and glibc's heap trimming then makes the cycle page-fault (a benchmark artefact that
/// doubled the measured time in some runs).
template <typename Body>
void TimeOnCopies(benchmark::State& state, const vif::Ekf& start, std::vector<double>* samples_s, Body body) {
  vif::Ekf ekf = start;
  for (auto _ : state) {
    ekf = start;
    const auto t0 = Clock::now();
    body(ekf);
    const double s = std::chrono::duration<double>(Clock::now() - t0).count();
    state.SetIterationTime(s);
    if (samples_s) samples_s->push_back(s);
    benchmark::DoNotOptimize(ekf);
  }
}

void PrintDistribution(const char* what, const std::vector<double>& samples_s) {
  if (samples_s.empty()) return;
  std::printf("%s over %zu cycles: p10 %.1f us, p50 %.1f us, p90 %.1f us, p99 %.1f us\n", what, samples_s.size(),
              1e6 * vif::eval::Percentile(samples_s, 0.1), 1e6 * vif::eval::Percentile(samples_s, 0.5),
              1e6 * vif::eval::Percentile(samples_s, 0.9), 1e6 * vif::eval::Percentile(samples_s, 0.99));
}

/// Console output plus the median time (ns) of every benchmark family, for the ratios.
class MedianReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs) {
      const bool single = r.run_type == Run::RT_Iteration && r.repetitions <= 1;
      if (r.error_occurred || !(single || r.aggregate_name == "median")) continue;
      medians_ns_[r.run_name.function_name] = r.GetAdjustedRealTime() * NsPer(r.time_unit);
    }
    ConsoleReporter::ReportRuns(runs);
  }
  std::optional<double> MedianNs(const std::string& name) const {
    const auto it = medians_ns_.find(name);
    if (it == medians_ns_.end()) return std::nullopt;
    return it->second;
  }

 private:
  static double NsPer(benchmark::TimeUnit u) {
    switch (u) {
      case benchmark::kNanosecond:
        return 1.0;
      case benchmark::kMicrosecond:
        return 1e3;
      case benchmark::kMillisecond:
        return 1e6;
      case benchmark::kSecond:
        return 1e9;
    }
    return 1.0;
  }
  std::map<std::string, double> medians_ns_;
};

double Min(const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); }
double Max(const std::vector<double>& v) { return *std::max_element(v.begin(), v.end()); }

}  // namespace

int main(int argc, char** argv) {
  // Defaults first, so that the same flags on the command line override them.
  std::string reps = "--benchmark_repetitions=9", aggr = "--benchmark_report_aggregates_only=true";
  std::vector<char*> args{argv[0], reps.data(), aggr.data()};
  for (int a = 1; a < argc; ++a) args.push_back(argv[a]);
  int n_args = static_cast<int>(args.size());
  benchmark::Initialize(&n_args, args.data());
  if (benchmark::ReportUnrecognizedArguments(n_args, args.data())) return 2;

  Scenario sc;
  const std::string problem = BuildScenario(&sc);
  if (!problem.empty()) {
    std::fprintf(stderr, "bench_ekf: setup failed: %s\n", problem.c_str());
    return 1;
  }
  const Cycle& target = sc.segment[sc.target];
  const int dim = static_cast<int>(vif::Ekf(*sc.target_start).FullCovariance().rows());
  vif::FrameReport total;
  for (const Cycle& c : sc.segment) {
    total.initialised += c.runner_report.initialised;
    total.evicted += c.runner_report.evicted;
    total.converted += c.runner_report.converted;
  }
  std::printf(
      "target cycle: %d IMU samples + UpdateFrame(%zu observations), %d features in "
      "state (covariance %dx%d), %d matched, %d used\n"
      "flight segment: %zu cycles, %d features initialised, %d evicted, %d converted to "
      "Euclidean\n",
      kImuPerFrame, target.obs.size(), kFeatures, dim, dim, target.runner_report.matched, target.runner_report.inliers,
      sc.segment.size(), total.initialised, total.evicted, total.converted);
  std::fflush(stdout);

  std::vector<double> cycle_samples_s, segment_samples_s;
  cycle_samples_s.reserve(1 << 16);
  const auto common = [](benchmark::internal::Benchmark* b) {
    b->Unit(benchmark::kMicrosecond)->ComputeStatistics("min", Min)->ComputeStatistics("max", Max);
  };

  common(benchmark::RegisterBenchmark("BM_EkfImageCycle", [&](benchmark::State& st) {
           TimeOnCopies(st, *sc.target_start, &cycle_samples_s, [&](vif::Ekf& ekf) {
             RunImuSteps(ekf, target.imu);
             benchmark::DoNotOptimize(ekf.UpdateFrame(target.t_frame_ns, target.obs));
           });
         })->UseManualTime());
  common(benchmark::RegisterBenchmark("BM_EkfImuSteps35", [&](benchmark::State& st) {
           TimeOnCopies(st, *sc.target_start, nullptr, [&](vif::Ekf& ekf) { RunImuSteps(ekf, target.imu); });
         })->UseManualTime());
  common(benchmark::RegisterBenchmark("BM_EkfUpdateFrame", [&](benchmark::State& st) {
           TimeOnCopies(st, *sc.target_after_imu, nullptr, [&](vif::Ekf& ekf) {
             benchmark::DoNotOptimize(ekf.UpdateFrame(target.t_frame_ns, target.obs));
           });
         })->UseManualTime());

  vif::Ekf no_map(sc.config);
  const vif::StateEstimate x0 = sc.target_start->Current();
  no_map.Initialize(x0.t_ns, x0.x, x0.P);
  common(benchmark::RegisterBenchmark("BM_EkfInertialCycleNoFeatures", [&](benchmark::State& st) {
           TimeOnCopies(st, no_map, nullptr, [&](vif::Ekf& ekf) {
             RunImuSteps(ekf, target.imu);
             benchmark::DoNotOptimize(ekf.UpdateFrame(target.t_frame_ns, {}));
           });
         })->UseManualTime());

  common(benchmark::RegisterBenchmark("BM_EkfFlightSegment", [&](benchmark::State& st) {
           TimeOnCopies(st, *sc.segment_start, nullptr, [&](vif::Ekf& ekf) {
             for (const Cycle& c : sc.segment) {
               const auto t0 = Clock::now();
               RunImuSteps(ekf, c.imu);
               benchmark::DoNotOptimize(ekf.UpdateFrame(c.t_frame_ns, c.obs));
               segment_samples_s.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
             }
           });
           st.SetItemsProcessed(st.iterations() * static_cast<int64_t>(sc.segment.size()));
         })->UseManualTime());

  common(benchmark::RegisterBenchmark("BM_EkfSnapshotCopy", [&](benchmark::State& st) {
    vif::Ekf copy = *sc.target_after_imu;
    for (auto _ : st) {
      copy = *sc.target_start;
      benchmark::DoNotOptimize(copy);
      copy = *sc.target_after_imu;
      benchmark::DoNotOptimize(copy);
    }
    st.SetItemsProcessed(2 * st.iterations());
  }));

  vif::Config flight_config;
  flight_config.sim.duration_s = 20.0;
  flight_config.sim.seed = 1;
  const vif::sim::Simulation flight = vif::sim::Simulate(flight_config);
  std::vector<double> smoother_samples_s;
  common(benchmark::RegisterBenchmark(
             "BM_SmootherFlight20s",
             [&](benchmark::State& st) {
               size_t images = 0;
               for (auto _ : st) {
                 vif::Smoother smoother(flight.config);
                 vif::RunOptions ro;
                 ro.init_from_ground_truth = true;
                 ro.quiet = true;
                 const vif::RunResult r = vif::RunEstimator(smoother, flight.log, flight.config, ro);
                 double seconds = 0;
                 for (const double s : r.frame_seconds) seconds += s;
                 smoother_samples_s.insert(smoother_samples_s.end(), r.frame_seconds.begin(), r.frame_seconds.end());
                 images += r.frame_seconds.size();
                 st.SetIterationTime(seconds);
               }
               st.SetItemsProcessed(static_cast<int64_t>(images));
             })
             ->UseManualTime()
             ->Iterations(1)
             ->Unit(benchmark::kMillisecond));

  const Eigen::Index n = dim;
  const Eigen::MatrixXd A = Eigen::MatrixXd::Random(n, n), B = Eigen::MatrixXd::Random(n, n);
  Eigen::MatrixXd C(n, n);
  common(benchmark::RegisterBenchmark("BM_BaselineMatmul198", [&](benchmark::State& st) {
    for (auto _ : st) {
      C.noalias() = A * B;
      benchmark::DoNotOptimize(C.data());
      benchmark::ClobberMemory();
    }
  }));

  MedianReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();

  std::printf("\n");
  PrintDistribution("BM_EkfImageCycle, each cycle", cycle_samples_s);
  PrintDistribution("BM_EkfFlightSegment, each cycle", segment_samples_s);
  const auto cycle = reporter.MedianNs("BM_EkfImageCycle");
  const auto base = reporter.MedianNs("BM_BaselineMatmul198");
  if (cycle)
    std::printf("median image cycle: %.1f us (target < 1000 us: %s)\n", *cycle / 1e3, *cycle < 1e6 ? "met" : "NOT met");
  if (cycle && base)
    std::printf("ratio image cycle / 198x198 matmul: %.2f (matmul median %.1f us)\n", *cycle / *base, *base / 1e3);
  if (!smoother_samples_s.empty()) {
    PrintDistribution("BM_SmootherFlight20s, each image cycle", smoother_samples_s);
    const double median = vif::eval::Percentile(smoother_samples_s, 0.5);
    std::printf("smoother median image cycle: %.2f ms (target < 15 ms: %s)\n", 1e3 * median,
                median < 15e-3 ? "met" : "NOT met");
    if (base) std::printf("ratio smoother image cycle / 198x198 matmul: %.1f\n", 1e9 * median / *base);
  }
  return 0;
}
