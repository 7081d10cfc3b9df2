// vif bench: time every estimator variant on a fixed simulated flight.
#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <sstream>

#include "commands.h"
#include "progress.h"
#include "vif/core/config.h"
#include "vif/eval/metrics.h"
#include "vif/io/json.h"
#include "vif/io/output_folder.h"
#include "vif/pipeline/compare.h"
#include "vif/sim/simulator.h"

namespace vif::cli {
namespace {

constexpr const char* kUsage =
    "Usage: vif bench [--duration S] [--repeats N] [--json FILE] [--quiet]\n"
    "\n"
    "Times every estimator variant on a fixed simulated flight: the built-in aggressive\n"
    "flight with the built-in AR.Drone rig (vif::Config{}, seed 1), S seconds long\n"
    "(default 20), each variant started from ground truth and run N times (default 5).\n"
    "Per run: median and 99th percentile of the wall time per image (one camera cycle:\n"
    "the IMU steps since the last image and the vision update) and the realtime factor\n"
    "(log time / wall time), and the median number of features in the state after each\n"
    "image and of those matched in it. Reported: the median over the runs of each, and\n"
    "the ratio of the per-image median to a baseline timed in the same process, a fixed\n"
    "dense workload (P -= L L^T with P 198x198 and L 198x60, the size of a 30-feature\n"
    "EKF update), so numbers from different machines can be compared. These are the\n"
    "numbers the estimators' speed targets are read from.\n"
    "\n"
    "Examples:\n"
    "  vif bench\n"
    "  vif bench --duration 10 --repeats 3 --json bench.json --quiet\n"
    "\n"
    "Exit status: 0 ok, 1 the JSON file cannot be written, 2 usage.";

/// Median wall time (ms) of one P -= L Lᵀ update, 198x198 with L 198x60, over 101 repetitions.
double BaselineMs() {
  Eigen::MatrixXd L(198, 60);
  for (Eigen::Index i = 0; i < L.size(); ++i) L.data()[i] = std::sin(0.37 * static_cast<double>(i));
  Eigen::MatrixXd P = Eigen::MatrixXd::Identity(198, 198) * 1e3;
  std::vector<double> ms;
  for (int r = 0; r < 101; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    P.noalias() -= L * L.transpose();
    ms.push_back(1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    P(0, 0) += 1e-9;  // keep the compiler from hoisting repetitions
  }
  if (!std::isfinite(P.sum())) ms.push_back(0.0);
  return eval::Percentile(ms, 0.5);
}

std::string Num(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

std::string Cell(const std::string& s, size_t w) { return s.size() >= w ? s : std::string(w - s.size(), ' ') + s; }

int Run(const Args& a) {
  const double duration = a.GetDouble("duration", 20.0);
  if (!(duration > 2))
    throw UsageError("flag '--duration' wants more than 2 seconds (the flight hovers for 1.5 s first)");
  const long long repeats = a.GetInt("repeats", 5);
  if (repeats < 1 || repeats > 1000) throw UsageError("flag '--repeats' wants an integer from 1 to 1000");
  const std::string json_path = a.Has("json") ? a.OutputPath("json") : "";
  if (!json_path.empty()) io::CheckJsonOutput(json_path, "bench", {});
  Config config;
  config.sim.duration_s = duration;
  config.sim.seed = 1;
  std::cout << "vif bench: simulating the built-in " << Num(duration, 1) << " s aggressive flight (seed 1)...\n";
  const sim::Simulation s = sim::Simulate(config);
  const double baseline_ms = BaselineMs();

  json::Value estimators = json::Value::object();
  std::ostringstream table;
  table << "variant               " << Cell("ms/image median", 16) << Cell("p99", 9) << Cell("realtime x", 12)
        << Cell("x baseline", 12) << Cell("in state", 10) << Cell("matched", 9) << "\n";
  ProgressBar bar(ProgressWanted(a.Has("quiet")));
  bool first = true;
  for (const Variant& v : DefaultVariants()) {
    std::vector<double> medians, p99s, realtimes, in_state, matched;
    json::Value runs = json::Value::array();
    for (long long r = 0; r < repeats; ++r) {
      if (!first) bar.Finish();
      first = false;
      bar.Start(v.name + " run " + std::to_string(r + 1) + "/" + std::to_string(repeats));
      Config c = s.config;
      c.model.kind = v.model;
      EstimatorOptions eo;
      eo.vision = v.vision;
      const auto estimator = MakeEstimator(v.estimator, c, eo);
      RunOptions ro;
      ro.init_from_ground_truth = true;
      ro.quiet = a.Has("quiet");
      ro.progress = bar.Callback();
      const RunResult run = RunEstimator(*estimator, s.log, c, ro);
      const double med = 1e3 * eval::Percentile(run.frame_seconds, 0.5);
      const double p99 = 1e3 * eval::Percentile(run.frame_seconds, 0.99);
      const double rt = run.wall_seconds > 0 ? run.log_seconds / run.wall_seconds : 0.0;
      std::vector<double> n_state, n_matched;
      for (const FrameReport& f : run.reports) {
        n_state.push_back(f.in_state);
        n_matched.push_back(f.inliers);
      }
      medians.push_back(med);
      p99s.push_back(p99);
      realtimes.push_back(rt);
      in_state.push_back(eval::Percentile(n_state, 0.5));
      matched.push_back(eval::Percentile(n_matched, 0.5));
      json::Value one = json::Value::object();
      one["per_image_median_ms"] = med;
      one["per_image_p99_ms"] = p99;
      one["realtime_factor"] = rt;
      one["images"] = static_cast<int64_t>(run.frames.size());
      one["features_in_state_median"] = in_state.back();
      one["features_matched_median"] = matched.back();
      runs.push_back(one);
    }
    const double med = eval::Percentile(medians, 0.5), p99 = eval::Percentile(p99s, 0.5),
                 rt = eval::Percentile(realtimes, 0.5);
    const double state_med = eval::Percentile(in_state, 0.5), matched_med = eval::Percentile(matched, 0.5);
    json::Value e = json::Value::object();
    e["estimator"] = v.estimator;
    e["model"] = ToString(v.model);
    e["vision"] = v.vision;
    e["per_image_median_ms"] = med;
    e["per_image_p99_ms"] = p99;
    e["realtime_factor"] = rt;
    e["ratio_to_baseline"] = baseline_ms > 0 ? med / baseline_ms : 0.0;
    e["features_in_state_median"] = state_med;
    e["features_matched_median"] = matched_med;
    e["runs"] = runs;
    estimators[v.name] = e;
    std::string name = v.name;
    name.resize(22, ' ');
    table << name << Cell(Num(med, 3), 16) << Cell(Num(p99, 3), 9) << Cell(Num(rt, 0), 12)
          << Cell(Num(baseline_ms > 0 ? med / baseline_ms : 0.0, 2), 12) << Cell(Num(state_med, 0), 10)
          << Cell(Num(matched_med, 0), 9) << "\n";
  }
  bar.Finish();
  std::cout << "\n"
            << table.str() << "\nmedians over " << repeats << " run(s) of " << s.stats.images
            << " images each; baseline (dense 198x198 update) " << Num(baseline_ms, 4) << " ms\n";

  if (!json_path.empty()) {
    json::Value j = json::Value::object();
    j["vif_version"] = VIF_VERSION;
    json::Value flight = json::Value::object();
    flight["trajectory"] = "aggressive";
    flight["duration_s"] = duration;
    flight["seed"] = 1;
    flight["images"] = static_cast<int64_t>(s.stats.images);
    flight["imu_samples"] = static_cast<int64_t>(s.stats.imu_samples);
    j["flight"] = flight;
    j["repeats"] = static_cast<int64_t>(repeats);
    json::Value baseline = json::Value::object();
    baseline["name"] = "dense_update_198x60";
    baseline["what"] = "median of P -= L L^T, P 198x198, L 198x60";
    baseline["median_ms"] = baseline_ms;
    j["baseline"] = baseline;
    j["estimators"] = estimators;
    io::WriteJsonOutput(j, json_path, "bench", {});
    std::cout << "wrote " << json_path << "\n";
  }
  return kExitOk;
}

}  // namespace

Command BenchCommand() {
  return {"bench",
          "time every estimator on a fixed simulated flight (median, p99, realtime factor)",
          kUsage,
          {{"duration", true, "flight length in seconds (default 20)"},
           {"repeats", true, "runs per variant (default 5)"},
           {"json", true, "also write the results as JSON to this file"},
           {"quiet", false, "no progress bar"}},
          Run};
}

}  // namespace vif::cli
