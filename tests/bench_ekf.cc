// Google Benchmark of the EKF's image cycle: 35 IMU samples (prediction + gyro and
// accel-drag update each) and one vision update with 30 features in the state.
// Target (issue): median cycle < 1 ms on the development machine.
//
// Setup, outside every timed region: a simulated flight (config/ardrone_sim.yaml,
// 30 features, dense landmarks, camera at imu rate / 35 so one frame = 35 IMU samples)
// is run with RunEstimator up to a frame in flight after which the filter holds 30
// features and the next frame updates with all 30; the filter is snapshotted there
// (Ekf is copyable) with the next cycle's inputs. Each timed iteration runs the cycle
// on a fresh copy of the snapshot; the copy is outside the manual timer
// (BM_EkfSnapshotCopy measures it separately).
//
// Benchmarks: BM_EkfImageCycle (the target), its two halves BM_EkfImuSteps35 and
// BM_EkfUpdateFrame, BM_EkfInertialCycleNoFeatures (same 35 IMU samples, no map),
// BM_EkfSnapshotCopy, and BM_BaselineMatmul198 (a 198x198 dense product, 198 = 18 + 30·6,
// the size of the full covariance) to express the cycle as a machine-independent ratio.
// Default: 9 repetitions, aggregates only; flags given on the command line win.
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
#include "vif/pipeline/runner.h"
#include "vif/sim/simulator.h"

namespace {

constexpr int kImuPerFrame = 35;
constexpr int kFeatures = 30;

/// One IMU step of the cycle: Propagate(u, dt) over [t_i, t_{i+1}), then UpdateImu(u_next).
struct ImuStep {
  vif::BodyImu<double> u;
  double dt = 0;
  vif::BodyImu<double> u_next;
};

/// The benchmarked cycle: the filter just after frame k, and frame k+1's inputs.
struct CycleScenario {
  vif::Config config;
  std::optional<vif::Ekf> snapshot;             ///< after frame k (30 features)
  std::optional<vif::Ekf> after_imu;            ///< snapshot + the 35 IMU steps
  std::vector<ImuStep> imu;                     ///< kImuPerFrame steps
  int64_t t_frame_ns = 0;                       ///< stamp of frame k+1
  std::vector<vif::FeatureObservation> obs;     ///< observations of frame k+1
  vif::FrameReport report;                      ///< what the cycle's vision update did
  /// RunEstimator's own wall time per image cycle, frames in flight with 30 features.
  std::vector<double> runner_cycle_s;
};

/// u in the body frame: \f$ \omega_B = R_{BI}\omega_I \f$, \f$ a_B = R_{BI} a_I \f$.
vif::BodyImu<double> ToBody(const vif::ImuSample& s, const Eigen::Matrix3d& R_B_I) {
  vif::BodyImu<double> u;
  u.w_B = R_B_I * s.w_I;
  u.a_B = R_B_I * s.a_I;
  return u;
}

/// Runs the cycle's IMU part on `ekf`.
void RunImuSteps(vif::Ekf& ekf, const std::vector<ImuStep>& steps) {
  for (const ImuStep& s : steps) {
    ekf.Propagate(s.u, s.dt);
    ekf.UpdateImu(s.u_next);
  }
}

/// Builds the scenario; returns an error message (empty when fine).
std::string BuildScenario(CycleScenario* sc) {
  vif::Config config = vif::LoadConfig(std::string(VIF_SOURCE_DIR) + "/config/ardrone_sim.yaml");
  config.features.min_tracked = kFeatures;
  config.features.max_in_state = kFeatures;
  config.sim.landmark_density_per_m2 = 6.0;  // ~95 observations per image
  config.sim.duration_s = 8.0;
  config.camera.rate_hz = config.imu.rate_hz / kImuPerFrame;
  const vif::sim::Simulation sim = vif::sim::Simulate(config);
  sc->config = sim.config;
  vif::RunOptions options;
  options.init_from_ground_truth = true;

  // Pick frame k: in flight (after the 1.5 s hover), 30 in the state, all 30 used at k+1.
  vif::Ekf probe(sc->config);
  const vif::RunResult full = vif::RunEstimator(probe, sim.log, sc->config, options);
  const int64_t t0 = sim.log.imu.front().t_ns;
  size_t k = 0;
  for (; k + 1 < full.reports.size(); ++k) {
    if ((full.frames[k].t_ns - t0) * 1e-9 >= 2.0 && full.reports[k].in_state == kFeatures &&
        full.reports[k + 1].inliers == kFeatures && full.reports[k + 1].initialised == 0)
      break;
  }
  if (k + 1 >= full.reports.size()) return "no frame in flight with 30 features and 30 inliers";
  for (size_t j = 1; j < full.reports.size(); ++j)
    if ((full.frames[j].t_ns - t0) * 1e-9 >= 2.0 && full.reports[j - 1].in_state == kFeatures)
      sc->runner_cycle_s.push_back(full.frame_seconds[j]);
  const int64_t t_k = full.frames[k].t_ns;
  sc->t_frame_ns = full.frames[k + 1].t_ns;

  // Snapshot: the same run stopped right after frame k (1 µs past it, well before the next IMU stamp).
  vif::Ekf ekf(sc->config);
  const int64_t t_init = vif::InitialEstimate(sim.log, sc->config, true).t_ns;
  options.duration_s = (t_k - t_init) * 1e-9 + 1e-6;
  vif::RunEstimator(ekf, sim.log, sc->config, options);
  if (ekf.Current().t_ns != t_k || ekf.features().size() != static_cast<size_t>(kFeatures))
    return "the snapshot is not at frame k with 30 features";

  const Eigen::Matrix3d R_B_I = sc->config.imu.q_B_I.normalized().toRotationMatrix();
  size_t i = 0;
  while (i < sim.log.imu.size() && sim.log.imu[i].t_ns < t_k) ++i;
  for (int s = 0; s < kImuPerFrame; ++s, ++i) {
    if (i + 1 >= sim.log.imu.size()) return "the log ends inside the cycle";
    sc->imu.push_back({ToBody(sim.log.imu[i], R_B_I),
                       (sim.log.imu[i + 1].t_ns - sim.log.imu[i].t_ns) * 1e-9,
                       ToBody(sim.log.imu[i + 1], R_B_I)});
  }
  if (sim.log.imu[i].t_ns != sc->t_frame_ns) return "frame k+1 is not 35 IMU samples after frame k";
  for (const auto& f : sim.log.features)
    if (f.t_ns == sc->t_frame_ns) sc->obs = f.observations;

  // The cycle on a copy must reproduce the runner's frame k+1 exactly.
  sc->snapshot.emplace(ekf);
  sc->after_imu.emplace(ekf);
  RunImuSteps(*sc->after_imu, sc->imu);
  vif::Ekf check = *sc->after_imu;
  sc->report = check.UpdateFrame(sc->t_frame_ns, sc->obs);
  const vif::StateEstimate got = check.Current();
  const vif::StateEstimate& want = full.frames[k + 1];
  if (got.t_ns != want.t_ns || got.x.ToAmbient() != want.x.ToAmbient() || got.P != want.P)
    return "the benchmarked cycle does not reproduce the runner's frame k+1";
  return "";
}

/// Runs the cycle-like `body` on a fresh copy of `start` per iteration; times only `body`.
/// The copy is assigned into one long-lived filter, so that its storage is reused as in a
/// real run: a new filter per iteration would allocate and free the 300 kB covariance each
/// time, and glibc's heap trimming then makes the cycle page-fault (a benchmark artefact
/// that doubled the measured time in some runs).
template <typename Body>
void TimeOnCopies(benchmark::State& state, const vif::Ekf& start, std::vector<double>* samples_s,
                  Body body) {
  using Clock = std::chrono::steady_clock;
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

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t idx = static_cast<size_t>(std::lround(p * static_cast<double>(v.size() - 1)));
  return v[idx];
}

/// Console output plus the median time (ns) of every benchmark family, for the ratios.
class MedianReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs) {
      const bool single = r.run_type == Run::RT_Iteration && r.repetitions <= 1;
      if (r.error_occurred || !(single || r.aggregate_name == "median")) continue;
      medians_ns_[r.run_name.function_name] = r.GetAdjustedRealTime() * Scale(r.time_unit);
    }
    ConsoleReporter::ReportRuns(runs);
  }
  std::optional<double> MedianNs(const std::string& name) const {
    const auto it = medians_ns_.find(name);
    if (it == medians_ns_.end()) return std::nullopt;
    return it->second;
  }

 private:
  static double Scale(benchmark::TimeUnit u) {
    switch (u) {
      case benchmark::kNanosecond: return 1.0;
      case benchmark::kMicrosecond: return 1e3;
      case benchmark::kMillisecond: return 1e6;
      case benchmark::kSecond: return 1e9;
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
  std::vector<char*> args{argv[0]};
  std::string reps = "--benchmark_repetitions=9", aggr = "--benchmark_report_aggregates_only=true";
  args.push_back(reps.data());
  args.push_back(aggr.data());
  for (int a = 1; a < argc; ++a) args.push_back(argv[a]);
  int n_args = static_cast<int>(args.size());
  benchmark::Initialize(&n_args, args.data());
  if (benchmark::ReportUnrecognizedArguments(n_args, args.data())) return 2;

  CycleScenario sc;
  const std::string problem = BuildScenario(&sc);
  if (!problem.empty()) {
    std::fprintf(stderr, "bench_ekf: setup failed: %s\n", problem.c_str());
    return 1;
  }
  const int dim = static_cast<int>(vif::Ekf(*sc.snapshot).FullCovariance().rows());
  std::printf("cycle: %d IMU samples + UpdateFrame(%zu observations); %zu features in state "
              "(covariance %dx%d); %d matched, %d used, %d converted to Euclidean, %d initialised\n",
              kImuPerFrame, sc.obs.size(), sc.snapshot->features().size(), dim, dim,
              sc.report.matched, sc.report.inliers, sc.report.converted, sc.report.initialised);
  std::fflush(stdout);

  std::vector<double> cycle_samples_s;
  cycle_samples_s.reserve(1 << 16);
  const auto common = [](benchmark::internal::Benchmark* b) {
    b->Unit(benchmark::kMicrosecond)->ComputeStatistics("min", Min)->ComputeStatistics("max", Max);
  };

  common(benchmark::RegisterBenchmark("BM_EkfImageCycle", [&](benchmark::State& st) {
    TimeOnCopies(st, *sc.snapshot, &cycle_samples_s, [&](vif::Ekf& ekf) {
      RunImuSteps(ekf, sc.imu);
      benchmark::DoNotOptimize(ekf.UpdateFrame(sc.t_frame_ns, sc.obs));
    });
  })->UseManualTime());
  common(benchmark::RegisterBenchmark("BM_EkfImuSteps35", [&](benchmark::State& st) {
    TimeOnCopies(st, *sc.snapshot, nullptr, [&](vif::Ekf& ekf) { RunImuSteps(ekf, sc.imu); });
  })->UseManualTime());
  common(benchmark::RegisterBenchmark("BM_EkfUpdateFrame", [&](benchmark::State& st) {
    TimeOnCopies(st, *sc.after_imu, nullptr, [&](vif::Ekf& ekf) {
      benchmark::DoNotOptimize(ekf.UpdateFrame(sc.t_frame_ns, sc.obs));
    });
  })->UseManualTime());

  vif::Ekf no_map(sc.config);
  const vif::StateEstimate x_k = sc.snapshot->Current();
  no_map.Initialize(x_k.t_ns, x_k.x, x_k.P);
  common(benchmark::RegisterBenchmark("BM_EkfInertialCycleNoFeatures", [&](benchmark::State& st) {
    TimeOnCopies(st, no_map, nullptr, [&](vif::Ekf& ekf) {
      RunImuSteps(ekf, sc.imu);
      benchmark::DoNotOptimize(ekf.UpdateFrame(sc.t_frame_ns, {}));
    });
  })->UseManualTime());

  common(benchmark::RegisterBenchmark("BM_EkfSnapshotCopy", [&](benchmark::State& st) {
    vif::Ekf copy = *sc.after_imu;
    for (auto _ : st) {
      copy = *sc.snapshot;
      benchmark::DoNotOptimize(copy);
      copy = *sc.after_imu;
      benchmark::DoNotOptimize(copy);
    }
    st.SetItemsProcessed(2 * st.iterations());
  }));

  const int n = 18 + 6 * kFeatures;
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

  const auto cycle = reporter.MedianNs("BM_EkfImageCycle");
  const auto base = reporter.MedianNs("BM_BaselineMatmul198");
  if (!cycle_samples_s.empty()) {
    std::printf("\nBM_EkfImageCycle per cycle over %zu cycles: p10 %.1f us, p50 %.1f us, "
                "p90 %.1f us, p99 %.1f us\n",
                cycle_samples_s.size(), 1e6 * Percentile(cycle_samples_s, 0.1),
                1e6 * Percentile(cycle_samples_s, 0.5), 1e6 * Percentile(cycle_samples_s, 0.9),
                1e6 * Percentile(cycle_samples_s, 0.99));
  }
  std::printf("RunEstimator's own timing, %zu image cycles in flight with 30 features: "
              "p10 %.1f us, p50 %.1f us, p90 %.1f us\n",
              sc.runner_cycle_s.size(), 1e6 * Percentile(sc.runner_cycle_s, 0.1),
              1e6 * Percentile(sc.runner_cycle_s, 0.5), 1e6 * Percentile(sc.runner_cycle_s, 0.9));
  if (cycle) {
    std::printf("median image cycle: %.1f us (target < 1000 us: %s)\n", *cycle / 1e3,
                *cycle < 1e6 ? "met" : "NOT met");
  }
  if (cycle && base) {
    std::printf("ratio image cycle / 198x198 matmul: %.2f (matmul median %.1f us)\n",
                *cycle / *base, *base / 1e3);
  }
  return 0;
}
