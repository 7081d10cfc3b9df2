// `vif compare`, `vif calibrate-drag`, `vif bench` and `vif demo` on the command line:
// --help with examples everywhere, exit statuses 0/1/2 and the messages for bad
// arguments and bad files, and what good runs write.
#include <gtest/gtest.h>

#include <cmath>

#include "support/test_support.h"
#include "vif/core/config.h"
#include "vif/io/json.h"
#include "vif/sim/simulator.h"

namespace vif {
namespace {

namespace fs = std::filesystem;
using test::RunVif;

std::string SimConfig() { return (test::SourceDir() / "config" / "ardrone_sim.yaml").string(); }

bool Contains(const std::string& text, const std::string& what) { return text.find(what) != std::string::npos; }

class ToolsCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir();
    Config c = LoadConfig(SimConfig());
    c.sim.duration_s = 6.0;
    c.imu.q_B_I = Eigen::Quaterniond(Eigen::AngleAxisd(0.2, Eigen::Vector3d(1, 1, 0).normalized()));
    sim::WriteSimulation(sim::Simulate(c), Flight());
    fs::copy(Flight(), NoGt(), fs::copy_options::recursive);
    fs::remove_all(NoGt() / "mav0" / "state_groundtruth_estimate0");
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static fs::path Flight() { return *dir_ / "flight"; }
  static fs::path NoGt() { return *dir_ / "flight_no_gt"; }
  static fs::path Tmp(const std::string& name) { return *dir_ / name; }
  static test::TempDir* dir_;
};
test::TempDir* ToolsCli::dir_ = nullptr;

TEST_F(ToolsCli, EverySubcommandHasHelpWithExamples) {
  for (const char* cmd : {"simulate", "run", "evaluate", "compare", "calibrate-drag", "demo", "bench"}) {
    const auto r = RunVif(std::string(cmd) + " --help");
    EXPECT_EQ(r.exit_status, 0) << cmd << "\n" << r.output;
    EXPECT_TRUE(Contains(r.output, "Usage: vif " + std::string(cmd))) << cmd << "\n" << r.output;
    EXPECT_TRUE(Contains(r.output, "Example")) << cmd << "\n" << r.output;
  }
  const auto top = RunVif("--help");
  EXPECT_EQ(top.exit_status, 0);
  for (const char* cmd : {"compare", "calibrate-drag", "demo", "bench"})
    EXPECT_TRUE(Contains(top.output, cmd)) << top.output;
}

// ---- compare ----

TEST_F(ToolsCli, CompareUsageErrorsExitTwo) {
  const std::string base = " --config " + SimConfig() + " --log " + Flight().string() + " --out " + Tmp("c").string();
  const std::pair<std::string, std::string> cases[] = {
      {"compare --log x --out y", "missing required flag '--config'"},
      {"compare --config x --out y", "missing required flag '--log'"},
      {"compare --config x --log y", "missing required flag '--out'"},
      {"compare" + base + " --align best", "flag '--align' wants none, se3, sim3 or posyaw, got 'best'"},
      {"compare" + base + " --variants ekf_drag,ukf",
       "unknown variant 'ukf' (known: ekf_drag, smoother_drag, batch_drag, ekf_strapdown, smoother_strapdown, "
       "ekf_drag_no_vision, or all)"},
      {"compare" + base + " --variants ekf_drag,ekf_drag", "lists 'ekf_drag' twice"},
      {"compare" + base + " --duration -3", "flag '--duration' wants a positive number of seconds"},
      {"compare" + base + " --duration soon", "flag '--duration' wants a number, got 'soon'"},
      {"compare" + base + " --plots", "unknown flag '--plots'"},
      {"compare" + base + " extra", "unexpected argument 'extra'"},
  };
  for (const auto& [args, message] : cases) {
    const auto r = RunVif(args);
    EXPECT_EQ(r.exit_status, 2) << args << "\n" << r.output;
    EXPECT_TRUE(Contains(r.output, message)) << args << "\n" << r.output;
    EXPECT_TRUE(Contains(r.output, "see 'vif compare --help'")) << r.output;
  }
  EXPECT_FALSE(fs::exists(Tmp("c")));
}

TEST_F(ToolsCli, CompareBadFilesExitOneNamingThem) {
  const std::string out = " --out " + Tmp("c").string();
  auto r = RunVif("compare --config " + SimConfig() + " --log " + Tmp("nope").string() + out);
  EXPECT_EQ(r.exit_status, 1) << r.output;
  EXPECT_TRUE(Contains(r.output, Tmp("nope").string())) << r.output;

  r = RunVif("compare --config " + SimConfig() + " --log " + NoGt().string() + out);
  EXPECT_EQ(r.exit_status, 1) << r.output;
  EXPECT_TRUE(Contains(r.output, NoGt().string() + ": no ground truth")) << r.output;

  test::WriteFile(Tmp("bad.yaml"), "model:\n  k1: fast\n");
  r = RunVif("compare --config " + Tmp("bad.yaml").string() + " --log " + Flight().string() + out);
  EXPECT_EQ(r.exit_status, 1) << r.output;
  EXPECT_TRUE(Contains(r.output, "bad.yaml")) << r.output;
  EXPECT_TRUE(Contains(r.output, "model.k1")) << r.output;

  r = RunVif("compare --config " + Tmp("missing.yaml").string() + " --log " + Flight().string() + out);
  EXPECT_EQ(r.exit_status, 1) << r.output;
  EXPECT_TRUE(Contains(r.output, "missing.yaml")) << r.output;
  EXPECT_FALSE(fs::exists(Tmp("c")));

  // An output folder that is not a comparison is never replaced.
  test::WriteFile(Tmp("precious") / "thesis.tex", "years of work");
  r = RunVif("compare --config " + SimConfig() + " --log " + Flight().string() + " --out " + Tmp("precious").string() +
             " --variants ekf_drag --init-from-gt --no-plots");
  EXPECT_EQ(r.exit_status, 1) << r.output;
  EXPECT_TRUE(Contains(r.output, "refusing to replace it")) << r.output;
  EXPECT_EQ(test::ReadFile(Tmp("precious") / "thesis.tex"), "years of work");
}

TEST_F(ToolsCli, CompareGoodRunWritesTheReportAndNoProgressWhenPiped) {
  const fs::path out = Tmp("cmp");
  const auto r = RunVif("compare --config " + SimConfig() + " --log " + Flight().string() + " --out " + out.string() +
                        " --init-from-gt --align none --variants ekf_drag,ekf_drag_no_vision --no-plots");
  ASSERT_EQ(r.exit_status, 0) << r.output;
  EXPECT_TRUE(Contains(r.output, "| ekf_drag | ")) << r.output;
  EXPECT_TRUE(Contains(r.output, "report:  " + (out / "report.md").string())) << r.output;
  EXPECT_FALSE(Contains(r.output, "\r")) << "progress bar drawn into a pipe";
  const json::Value m = json::ReadFile(out / "metrics.json");
  EXPECT_EQ(m.size(), 2u);
  EXPECT_GT(m.at("ekf_drag").at("pairs").get<int64_t>(), 30);
  const std::string report = test::ReadFile(out / "report.md");
  EXPECT_TRUE(Contains(report, "- config: " + SimConfig())) << report;
  EXPECT_TRUE(Contains(report, "- log: " + Flight().string())) << report;
  EXPECT_TRUE(Contains(report, "- vif ")) << report;
  EXPECT_TRUE(Contains(report, "\nGenerated 20")) << report;
  EXPECT_TRUE(fs::exists(out / "ekf_drag" / "summary.json"));
  EXPECT_TRUE(fs::exists(out / "ekf_drag" / "config.yaml"));
}

TEST_F(ToolsCli, CompareWithoutGnuplotSaysSoAndKeepsDataAndScripts) {
  const fs::path out = Tmp("cmp_nognuplot");
  setenv("VIF_GNUPLOT", "/nonexistent/gnuplot", 1);
  const auto r = RunVif("compare --config " + SimConfig() + " --log " + Flight().string() + " --out " + out.string() +
                        " --init-from-gt --variants ekf_drag,batch_drag --quiet");
  unsetenv("VIF_GNUPLOT");
  EXPECT_EQ(r.exit_status, 0) << r.output;
  EXPECT_TRUE(Contains(r.output, "warning: plots not rendered: gnuplot was not found")) << r.output;
  EXPECT_TRUE(Contains(r.output, "gnuplot-nox")) << r.output;
  EXPECT_TRUE(fs::exists(out / "plots" / "ekf_drag_position.gp"));
  EXPECT_TRUE(fs::exists(out / "plots" / "ekf_drag.dat"));
  EXPECT_FALSE(fs::exists(out / "plots" / "ekf_drag_position.png"));
  // The batch writes no covariance: its error plots have no ±3σ band and say why.
  const std::string ekf_gp = test::ReadFile(out / "plots" / "ekf_drag_position.gp");
  const std::string batch_gp = test::ReadFile(out / "plots" / "batch_drag_position.gp");
  EXPECT_TRUE(Contains(ekf_gp, "title \"±3σ\"")) << ekf_gp;
  EXPECT_FALSE(Contains(batch_gp, "±3σ")) << batch_gp;
  EXPECT_TRUE(Contains(batch_gp, "this estimator writes no covariance")) << batch_gp;
}

// ---- calibrate-drag ----

TEST_F(ToolsCli, CalibrateDragUsageErrorsExitTwo) {
  const std::string log = " --log " + Flight().string();
  const std::pair<std::string, std::string> cases[] = {
      {"calibrate-drag", "missing required flag '--log'"},
      {"calibrate-drag" + log + " --cutoff-hz fast", "flag '--cutoff-hz' wants a number, got 'fast'"},
      {"calibrate-drag" + log + " --cutoff-hz 0", "flag '--cutoff-hz' wants a positive frequency in Hz"},
      {"calibrate-drag" + log + " --start -1", "flag '--start' wants seconds >= 0"},
      {"calibrate-drag" + log + " --start 5 --end 2", "flag '--end' must be after --start"},
      {"calibrate-drag" + log + " --json", "flag '--json' needs a value"},
      {"calibrate-drag" + log + " --k1 0.3", "unknown flag '--k1'"},
  };
  for (const auto& [args, message] : cases) {
    const auto r = RunVif(args);
    EXPECT_EQ(r.exit_status, 2) << args << "\n" << r.output;
    EXPECT_TRUE(Contains(r.output, message)) << args << "\n" << r.output;
  }
}

TEST_F(ToolsCli, CalibrateDragBadFilesExitOne) {
  auto r = RunVif("calibrate-drag --log " + Tmp("nope").string());
  EXPECT_EQ(r.exit_status, 1) << r.output;
  EXPECT_TRUE(Contains(r.output, Tmp("nope").string() + ": no such log folder")) << r.output;

  r = RunVif("calibrate-drag --log " + NoGt().string() + " --json " + Tmp("drag_nogt.json").string());
  EXPECT_EQ(r.exit_status, 1) << r.output;
  EXPECT_TRUE(Contains(r.output, "no ground truth with velocity")) << r.output;
  EXPECT_FALSE(fs::exists(Tmp("drag_nogt.json")));

  r = RunVif("calibrate-drag --log " + Flight().string() + " --end 1.2");
  EXPECT_EQ(r.exit_status, 1) << r.output;
  EXPECT_TRUE(Contains(r.output, "k1 is not observable") || Contains(r.output, "at least 100")) << r.output;

  // A broken IMU row: file and line.
  fs::copy(Flight(), Tmp("broken"), fs::copy_options::recursive);
  const fs::path imu = Tmp("broken") / "mav0" / "imu0" / "data.csv";
  std::string text = test::ReadFile(imu);
  size_t line_start = 0;
  for (int i = 0; i < 4; ++i) line_start = text.find('\n', line_start) + 1;  // line 5
  text.insert(line_start, "garbage,row\n");
  test::WriteFile(imu, text);
  r = RunVif("calibrate-drag --log " + Tmp("broken").string());
  EXPECT_EQ(r.exit_status, 1) << r.output;
  EXPECT_TRUE(Contains(r.output, "data.csv:5")) << r.output;

  r = RunVif("calibrate-drag --log " + Flight().string() + " --config " + Tmp("missing.yaml").string());
  EXPECT_EQ(r.exit_status, 1) << r.output;
  EXPECT_TRUE(Contains(r.output, "missing.yaml")) << r.output;

  r = RunVif("calibrate-drag --log " + Flight().string() + " --json " + (Tmp("no_dir") / "x.json").string());
  EXPECT_EQ(r.exit_status, 1) << r.output;
  EXPECT_TRUE(Contains(r.output, "no_dir")) << r.output;
}

TEST_F(ToolsCli, CalibrateDragWritesJsonAndAConfigTheRunnerLoads) {
  const auto r = RunVif("calibrate-drag --log " + Flight().string() + " --config " + SimConfig() + " --json " +
                        Tmp("drag.json").string() + " --write-config " + Tmp("rig.yaml").string());
  ASSERT_EQ(r.exit_status, 0) << r.output;
  EXPECT_TRUE(Contains(r.output, "k1 ")) << r.output;
  EXPECT_TRUE(Contains(r.output, "R^2 x, y")) << r.output;
  const json::Value j = json::ReadFile(Tmp("drag.json"));
  const char* keys[] = {"k1", "bias_xy", "r2_xy", "residual_std_xy", "thrust_axis_imu", "samples"};
  for (size_t k = 0; k < std::size(keys); ++k) EXPECT_EQ(std::next(j.begin(), k).key(), keys[k]);
  EXPECT_NEAR(j.at("k1").get<double>(), 0.3, 0.03);  // the simulator's k1, from 6 s of flight
  const Eigen::Vector3d axis(j.at("thrust_axis_imu").at(0).get<double>(), j.at("thrust_axis_imu").at(1).get<double>(),
                             j.at("thrust_axis_imu").at(2).get<double>());
  const Eigen::Matrix3d R_B_I = Eigen::AngleAxisd(0.2, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
  EXPECT_LT(std::acos(std::min(1.0, axis.dot(R_B_I.row(2).transpose()))), 0.5 * M_PI / 180.0) << axis.transpose();
  const Config rig = LoadConfig(Tmp("rig.yaml"));
  EXPECT_DOUBLE_EQ(rig.model.k1, j.at("k1").get<double>());
  EXPECT_LT(rig.imu.q_B_I.angularDistance(Eigen::Quaterniond(R_B_I)), 1.0 * M_PI / 180.0);
}

// ---- bench ----

TEST_F(ToolsCli, BenchUsageAndBadFiles) {
  const std::pair<std::string, std::string> cases[] = {
      {"bench --repeats 0", "flag '--repeats' wants an integer from 1 to 1000"},
      {"bench --repeats two", "flag '--repeats' wants an integer, got 'two'"},
      {"bench --duration 1", "flag '--duration' wants more than 2 seconds"},
      {"bench --fast", "unknown flag '--fast'"},
  };
  for (const auto& [args, message] : cases) {
    const auto r = RunVif(args);
    EXPECT_EQ(r.exit_status, 2) << args << "\n" << r.output;
    EXPECT_TRUE(Contains(r.output, message)) << args << "\n" << r.output;
  }
  const auto r = RunVif("bench --duration 3 --repeats 1 --json " + (Tmp("no_dir") / "b.json").string());
  EXPECT_EQ(r.exit_status, 1) << r.output;
  EXPECT_TRUE(Contains(r.output, "does not exist")) << r.output;
}

TEST_F(ToolsCli, BenchPrintsTheTableAndJson) {
  const auto r = RunVif("bench --duration 4 --repeats 2 --quiet --json " + Tmp("bench.json").string());
  ASSERT_EQ(r.exit_status, 0) << r.output;
  EXPECT_TRUE(Contains(r.output, "ms/image median")) << r.output;
  EXPECT_FALSE(Contains(r.output, "\r"));
  const json::Value j = json::ReadFile(Tmp("bench.json"));
  EXPECT_EQ(j.at("repeats").get<int64_t>(), 2);
  EXPECT_GT(j.at("baseline").at("median_ms").get<double>(), 0.0);
  for (const char* v : {"ekf_drag", "ekf_strapdown", "ekf_drag_no_vision"}) {
    const json::Value& e = j.at("estimators").at(v);
    EXPECT_GT(e.at("per_image_median_ms").get<double>(), 0.0) << v;
    EXPECT_GE(e.at("per_image_p99_ms").get<double>(), e.at("per_image_median_ms").get<double>()) << v;
    EXPECT_GT(e.at("realtime_factor").get<double>(), 1.0) << v;
    EXPECT_EQ(e.at("runs").size(), 2u) << v;
    EXPECT_NEAR(e.at("ratio_to_baseline").get<double>(),
                e.at("per_image_median_ms").get<double>() / j.at("baseline").at("median_ms").get<double>(), 1e-9);
  }
  // How many features the timed estimators carried (the speed targets name a count).
  EXPECT_TRUE(Contains(r.output, "in state")) << r.output;
  for (const char* v : {"ekf_drag", "smoother_drag"}) {
    const json::Value& e = j.at("estimators").at(v);
    EXPECT_GE(e.at("features_in_state_median").get<double>(), e.at("features_matched_median").get<double>()) << v;
    EXPECT_GT(e.at("features_matched_median").get<double>(), 5.0) << v;
    EXPECT_LE(e.at("features_in_state_median").get<double>(), Config{}.features.max_in_state) << v;
  }
  EXPECT_EQ(j.at("estimators").at("ekf_drag_no_vision").at("features_in_state_median").get<double>(), 0.0);
}

// ---- demo ----

TEST_F(ToolsCli, DemoUsageAndBadOutputFolder) {
  auto r = RunVif("demo --duration 1");
  EXPECT_EQ(r.exit_status, 2) << r.output;
  EXPECT_TRUE(Contains(r.output, "flag '--duration' wants more than 2 seconds")) << r.output;
  r = RunVif("demo --log x");
  EXPECT_EQ(r.exit_status, 2) << r.output;
  EXPECT_TRUE(Contains(r.output, "unknown flag '--log'")) << r.output;
  test::WriteFile(Tmp("notes") / "todo.txt", "keep");
  r = RunVif("demo --duration 3 --quiet --no-plots --out " + Tmp("notes").string());
  EXPECT_EQ(r.exit_status, 1) << r.output;
  EXPECT_TRUE(Contains(r.output, "refusing to replace it")) << r.output;
  EXPECT_EQ(test::ReadFile(Tmp("notes") / "todo.txt"), "keep");
}

TEST_F(ToolsCli, DemoRunsCompareAndSaysWhereTheReportIs) {
  const fs::path out = Tmp("demo");
  const auto r = RunVif("demo --duration 5 --quiet --out " + out.string());
  ASSERT_EQ(r.exit_status, 0) << r.output;
  EXPECT_TRUE(Contains(r.output, "| ekf_drag | ")) << r.output;
  EXPECT_TRUE(Contains(r.output, "| ekf_drag_no_vision | ")) << r.output;
  EXPECT_TRUE(Contains(r.output, "report:  " + (out / "report.md").string())) << r.output;
  EXPECT_TRUE(fs::exists(out / "report.md"));
  EXPECT_TRUE(fs::exists(out / "flight" / "mav0" / "imu0" / "data.csv"));
  EXPECT_TRUE(fs::exists(out / "plots" / "ekf_drag_position.gp"));
  // Run again over the previous demo: replaced, not refused.
  const auto again = RunVif("demo --duration 3 --quiet --no-plots --out " + out.string());
  EXPECT_EQ(again.exit_status, 0) << again.output;
  EXPECT_FALSE(fs::exists(out / "plots"));
}

}  // namespace
}  // namespace vif
