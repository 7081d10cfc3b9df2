// vif run: one estimator over one flight log, into a run folder.
#include <algorithm>
#include <iostream>

#include "commands.h"
#include "progress.h"
#include "vif/core/config.h"
#include "vif/frontend/tracker.h"
#include "vif/frontend/tracking_report.h"
#include "vif/frontend/tracking_score.h"
#include "vif/io/euroc.h"
#include "vif/io/output_folder.h"
#include "vif/pipeline/compare.h"
#include "vif/pipeline/runner.h"

namespace vif::cli {

Command RunCommand() {
  Command c;
  c.name = "run";
  c.summary = "run an estimator over a flight log";
  c.usage =
      "Usage: vif run --estimator ekf|smoother|batch --config FILE --log DIR --out DIR\n"
      "               [--model drag|strapdown|constvel] [--init-from-gt] [--no-vision]\n"
      "               [--imu-rate] [--duration S] [--track] [--matcher patch|orb]\n"
      "               [--score-tracks]\n\n"
      "Writes DIR/trajectory.tum (IMU-frame pose in the world at every image), states.csv\n"
      "(full state and covariance diagonal), timing.csv, summary.json and config.yaml.\n"
      "Features come from the log's features0; a log with cam0 images and no features0 (or\n"
      "--track) is tracked by the image front end (frontend.matcher, or --matcher), and spans\n"
      "where it lost track are reported (summary.json events 'lost_track'). On a rendered log\n"
      "(vif simulate --images), --score-tracks scores the front end against the rendered room\n"
      "(mav0/cam0/render.yaml) and the ground truth: a match is correct within 2 px of the true\n"
      "pixel of the surface point its feature was first seen on; DIR gets tracking_score.csv\n"
      "(per image) and tracking_score_per_s.csv (per second).\n"
      "An existing DIR is replaced only if it is empty or an earlier run folder (it holds\n"
      ".vif-output naming run), never the log or the config (see README, Output folders).\n\n"
      "Examples:\n"
      "  vif simulate --out /tmp/flight\n"
      "  vif run --estimator ekf --config config/ardrone_sim.yaml --log /tmp/flight --out /tmp/run\n"
      "  vif run --estimator ekf --config config/ardrone_sim.yaml --log /tmp/flight --out /tmp/run_sd \\\n"
      "          --model strapdown --init-from-gt";
  c.flags = {{"estimator", true, "ekf | smoother | batch"},
             {"config", true, "rig and estimator config (YAML)"},
             {"log", true, "ASL/EuRoC folder holding mav0/"},
             {"out", true,
              "run folder to write (replaced only when the run succeeds, and only an empty or earlier run folder)"},
             {"model", true, "process model: drag (default) | strapdown | constvel"},
             {"init-from-gt", false, "initialise from the log's first ground-truth state"},
             {"no-vision", false, "inertial + drag only"},
             {"imu-rate", false, "write the trajectory at every IMU sample"},
             {"duration", true, "use only the first S seconds of the log"},
             {"track", false, "track the cam0 images even when the log has features0"},
             {"matcher", true, "image front end: patch (active search, default) | orb (no motion prior)"},
             {"score-tracks", false, "score the front end against the rendered room's geometry (rendered logs)"},
             {"quiet", false, "no progress bar"}};
  c.run = [](const Args& a) -> int {
    const std::string estimator = a.Require("estimator");
    const std::vector<std::string> known = KnownEstimators();
    if (std::find(known.begin(), known.end(), estimator) == known.end())
      throw UsageError("--estimator must be ekf, smoother or batch, got '" + estimator + "'");
    const std::filesystem::path log_dir = a.Require("log");
    const std::filesystem::path out = a.OutputPath("out");
    const std::filesystem::path config_path = a.Require("config");
    io::CheckOutputFolder(out, "run", {log_dir, config_path});  // before the run, not after it
    Config config = LoadConfig(config_path, log_dir);
    if (a.Has("model")) config.model.kind = ParseProcessModelKind(a.Get("model"));
    if (a.Has("imu-rate")) config.ekf.output_imu_rate = true;
    RunOptions options;
    options.init_from_ground_truth = a.Has("init-from-gt") || config.init.from_ground_truth;
    options.output_imu_rate = config.ekf.output_imu_rate;
    if (a.Has("duration")) {
      const double d = a.GetDouble("duration", 0);
      if (!(d > 0)) throw UsageError("--duration must be positive");
      options.duration_s = d;
    }
    const FlightLog log = ReadFlightLog(log_dir, LogReadOptionsFor(config));
    // Shown now: they may explain a failure later in the run (summary.json keeps them too).
    for (const auto& w : log.warnings) std::cerr << "warning: " << w << "\n";
    if (log.images.empty() && log.features.empty() && !a.Has("no-vision"))
      throw InputError(log_dir.string(), 0,
                       "the log has neither mav0/cam0/data.csv nor mav0/features0/data.csv: there is nothing "
                       "to see (give --no-vision for an inertial-only run)");
    // Track the cam0 images when there is no features0, or with --track.
    if (a.Has("matcher")) {
      const std::string m = a.Get("matcher");
      try {
        config.frontend.matcher = ParseFrontendMatcher(m);
      } catch (const InputError&) {
        throw UsageError("--matcher must be patch or orb, got '" + m + "'");
      }
    }
    if (a.Has("track") && log.images.empty())
      throw UsageError("--track: the log has no cam0 images (mav0/cam0/data.csv) to track");
    std::unique_ptr<frontend::ImageFrontend> tracker;
    if (!log.images.empty() && (a.Has("track") || log.features.empty())) {
      tracker = frontend::MakeFrontend(config, log.root / "mav0" / "cam0" / "data");
      options.observations = tracker.get();
    }
    std::unique_ptr<frontend::SurfaceTruth> truth;
    std::unique_ptr<frontend::ScoredSource> scored;
    if (a.Has("score-tracks")) {
      if (!tracker) throw UsageError("--score-tracks: no image front end runs (give --track on a log with features0)");
      truth = std::make_unique<frontend::SurfaceTruth>(
          frontend::ReadRenderedRoom(log.root / "mav0" / "cam0" / "render.yaml"), log, config);
      scored = std::make_unique<frontend::ScoredSource>(*tracker, *truth, config);
      options.observations = scored.get();
    }
    EstimatorOptions estimator_options;
    estimator_options.vision = !a.Has("no-vision");
    const std::unique_ptr<Estimator> est = MakeEstimator(estimator, config, estimator_options);
    ProgressBar bar(ProgressWanted(a.Has("quiet")));
    bar.Start("run " + estimator);
    options.progress = bar.Callback();
    RunResult result = RunEstimator(*est, log, config, options);
    bar.Finish();
    // Lost-track spans go into summary.json's events.
    std::vector<RunEvent> losses;
    if (tracker) {
      losses = frontend::TrackingLossEvents(result, tracker->frame_stats(), 1.0 / config.camera.rate_hz);
      result.events.insert(result.events.end(), losses.begin(), losses.end());
    }
    std::vector<std::pair<std::string, std::string>> extra_files;
    if (scored) {
      const std::vector<frontend::FrameScore>& frames = scored->score().frames;
      const int64_t t0 = frames.empty() ? 0 : frames.front().t_ns;
      extra_files = {{"tracking_score.csv", frontend::ScoresCsv(frames, t0)},
                     {"tracking_score_per_s.csv", frontend::ScoresCsv(frontend::ScoresPerSpan(frames, 1.0), t0)}};
    }
    WriteRunFolder(result, log, config, out, extra_files);
    for (size_t k = log.warnings.size(); k < result.warnings.size(); ++k)
      std::cerr << "warning: " << result.warnings[k] << "\n";
    for (const auto& e : result.events)
      std::cerr << (e.kind == "standstill" ? "note: " : "degraded: ") << e.kind << ": " << e.detail << "\n";
    std::cout << "vif run: " << estimator << " on " << log_dir.string() << ": " << result.frames.size() << " images, "
              << result.log_seconds << " s of log in " << result.wall_seconds << " s; wrote " << out.string() << "\n";
    if (tracker) std::cout << frontend::TrackingSummary(*tracker, losses, result.log_seconds) << "\n";
    if (scored) std::cout << frontend::ScoreSummary(scored->score().total, "the rendered room") << "\n";
    return kExitOk;
  };
  return c;
}

}  // namespace vif::cli
