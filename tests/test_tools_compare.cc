// The comparison library behind `vif compare` / `vif demo`: run folders, metrics.json,
// report.md, plot data, scripts and PNGs, failures, and the all-or-nothing output folder.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <numeric>
#include <stdexcept>

#include "support/test_support.h"
#include "vif/core/config.h"
#include "vif/core/error.h"
#include "vif/core/so3.h"
#include "vif/io/json.h"
#include "vif/pipeline/compare.h"
#include "vif/sim/simulator.h"

namespace vif {
namespace {

namespace fs = std::filesystem;

bool GnuplotAvailable() { return std::system("gnuplot --version >/dev/null 2>&1") == 0; }

class CompareTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    Config c;
    c.sim.duration_s = 8.0;
    sim_ = new sim::Simulation(sim::Simulate(c));
    sim_->log.root = "/simulated/flight";
  }
  static void TearDownTestSuite() {
    delete sim_;
    sim_ = nullptr;
  }
  CompareOptions Options() const {
    CompareOptions o;
    o.variants = DefaultVariants();
    o.run.init_from_ground_truth = true;
    o.alignment = eval::AlignmentMode::kNone;
    o.config_name = "config/test.yaml";
    o.generated_at = "2000-01-01T00:00:00Z";
    return o;
  }
  static sim::Simulation* sim_;
  test::TempDir dir_;
};
sim::Simulation* CompareTest::sim_ = nullptr;

TEST_F(CompareTest, WritesRunFoldersMetricsReportAndPlots) {
  const fs::path out = dir_ / "cmp";
  const CompareResult r = Compare(sim_->config, sim_->log, Options(), out);
  ASSERT_EQ(r.variants.size(), 6u);
  for (const auto& v : r.variants) {
    ASSERT_TRUE(v.ok()) << v.variant.name << ": " << v.error;
    for (const char* f : {"trajectory.tum", "states.csv", "summary.json", "config.yaml"})
      EXPECT_TRUE(fs::exists(out / v.variant.name / f)) << v.variant.name << "/" << f;
    EXPECT_EQ(v.evaluation.pairs, v.run.frames.size());
    EXPECT_GT(v.evaluation.coverage, 0.95);
    // The batch has no marginal covariances (documented): no NEES at all.
    if (v.variant.estimator == "batch") {
      EXPECT_FALSE(v.evaluation.nees.has_value()) << v.variant.name;
    } else {
      ASSERT_TRUE(v.evaluation.nees.has_value()) << v.variant.name;
      EXPECT_GT(v.evaluation.nees->count, 0u) << v.variant.name;
    }
  }
  const auto by_name = [&](const std::string& n) -> const VariantResult& {
    for (const auto& v : r.variants)
      if (v.variant.name == n) return v;
    throw std::runtime_error("no variant " + n);
  };
  // The paper's point: vision + drag beats drag alone by far.
  EXPECT_LT(by_name("ekf_drag").evaluation.ate_m.rmse, 0.5 * by_name("ekf_drag_no_vision").evaluation.ate_m.rmse);

  const json::Value m = json::ReadFile(out / "metrics.json");
  ASSERT_EQ(m.size(), 6u);
  for (const char* name :
       {"ekf_drag", "smoother_drag", "batch_drag", "ekf_strapdown", "smoother_strapdown", "ekf_drag_no_vision"}) {
    const json::Value& e = m.at(name);
    for (const char* key : {"pairs", "coverage", "ate_rmse_m", "ate_mean_m", "ate_median_m", "ate_max_m", "rms_xyz_m",
                            "rot_rmse_deg", "scale", "sim3_scale", "rpe", "nees", "timing"})
      EXPECT_TRUE(e.contains(key)) << name << " lacks " << key;
    EXPECT_EQ(e.at("rms_xyz_m").size(), 3u);
    EXPECT_GT(e.at("timing").at("per_image").at("median_ms").get<double>(), 0.0);
  }
  EXPECT_DOUBLE_EQ(m.at("ekf_drag").at("ate_rmse_m").get<double>(), r.variants[0].evaluation.ate_m.rmse);

  const std::string report = test::ReadFile(out / "report.md");
  for (const char* s :
       {"| estimator | RMS x (m) | RMS y (m) | RMS z (m) | ATE (m) | sim3 scale | rot (deg) | ms/image median",
        "| ekf_drag | ", "| smoother_drag | ", "| batch_drag | ", "| ekf_strapdown | ", "| smoother_strapdown | ",
        "| ekf_drag_no_vision | ", "## Consistency", "## Provenance", "- config: config/test.yaml",
        "- log: /simulated/flight", "- alignment: none", "- initialisation: from ground truth",
        "\nGenerated 2000-01-01T00:00:00Z\n"})
    EXPECT_NE(report.find(s), std::string::npos) << "report.md lacks: " << s << "\n" << report;

  for (const auto& v : r.variants) {
    EXPECT_TRUE(fs::exists(out / "plots" / (v.variant.name + ".dat")));
    for (const char* q : {"position", "velocity", "attitude"})
      EXPECT_TRUE(fs::exists(out / "plots" / (v.variant.name + "_" + q + ".gp")));
  }
  EXPECT_EQ(r.plots.scripts.size(), 20u);
  if (!GnuplotAvailable()) GTEST_SKIP() << "gnuplot not installed: PNGs not checked";
  ASSERT_TRUE(r.plots.rendered) << r.plots.message;
  ASSERT_EQ(r.plots.pngs.size(), 20u);
  for (const auto& png : r.plots.pngs) {
    const std::string bytes = test::ReadFile(out / "plots" / png);
    ASSERT_GT(bytes.size(), 10000u) << png;
    EXPECT_EQ(bytes.substr(1, 3), "PNG") << png;
    EXPECT_NE(report.find("(plots/" + png + ")"), std::string::npos) << png << " not linked in report.md";
  }
  EXPECT_FALSE(fs::exists(out / "plots" / "gnuplot.log"));
  // Nothing left beside the output folder.
  size_t entries = 0;
  for (const auto& e : fs::directory_iterator(dir_.path())) entries += e.path() != out ? 1 : 0;
  EXPECT_EQ(entries, 0u);
}

TEST_F(CompareTest, SeriesAgreeWithTheEvaluation) {
  CompareOptions o = Options();
  o.variants.resize(1);
  o.plots.enabled = false;
  const CompareResult r = Compare(sim_->config, sim_->log, o, dir_ / "cmp");
  ASSERT_TRUE(r.variants[0].ok()) << r.variants[0].error;
  const auto& v = r.variants[0];
  const std::vector<SeriesRow> rows = ComparisonSeries(v.run, sim_->log, v.config, v.evaluation.transform);
  ASSERT_EQ(rows.size(), v.run.frames.size());
  double nees_p = 0, nees_t = 0, sq = 0;
  for (const auto& row : rows) {
    nees_p += row.nees_p;
    nees_t += row.nees_theta;
    sq += row.e_p.squaredNorm();
    EXPECT_LT((row.e_p - (row.p_est - row.p_gt)).norm(), 1e-12);
    EXPECT_LT(row.e_rpy_deg.cwiseAbs().maxCoeff(), 5.0);  // vision + drag from the truth: small
    EXPECT_GT(row.sigma_p.minCoeff(), 0.0);
    EXPECT_GT(row.sigma_rpy_deg.minCoeff(), 0.0);
  }
  const double n = static_cast<double>(rows.size());
  EXPECT_NEAR(nees_p / n, v.evaluation.nees->position_mean, 1e-6 * v.evaluation.nees->position_mean);
  EXPECT_NEAR(nees_t / n, v.evaluation.nees->rotation_mean, 1e-6 * v.evaluation.nees->rotation_mean);
  EXPECT_NEAR(std::sqrt(sq / n), v.evaluation.ate_m.rmse, 1e-9);
  EXPECT_FALSE(fs::exists(dir_ / "cmp" / "plots"));
  EXPECT_NE(test::ReadFile(dir_ / "cmp" / "report.md").find("Plots were not requested"), std::string::npos);
}

TEST(ComparisonSeries, AttitudeErrorsStayContinuousPastHalfATurn) {
  FlightLog log;
  RunResult run;
  for (int k = 0; k < 12; ++k) {
    const int64_t t = k * 100000000LL;
    log.imu.push_back({t, Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 9.81)});
    GroundTruthState g;
    g.t_ns = t;
    log.ground_truth.push_back(g);
    StateEstimate e;
    e.t_ns = t;
    e.x.q_W_B = Eigen::Quaterniond(Eigen::AngleAxisd(k * 40.0 * M_PI / 180.0, Eigen::Vector3d::UnitZ()));
    e.P = TangentMatrix::Identity() * 1e-4;
    run.frames.push_back(e);
  }
  const std::vector<SeriesRow> rows = ComparisonSeries(run, log, Config{}, eval::Similarity3{});
  ASSERT_EQ(rows.size(), 12u);
  for (int k = 0; k < 12; ++k) {
    EXPECT_NEAR(rows[k].e_rpy_deg.z(), k * 40.0, 1e-9) << k;  // 440 deg at the end, no jump
    EXPECT_NEAR(rows[k].rpy_est_deg.z(), k * 40.0, 1e-9) << k;
    EXPECT_NEAR(rows[k].sigma_rpy_deg.z(), 0.01 * 180.0 / M_PI, 1e-9) << k;
    EXPECT_NEAR(rows[k].t_s, 0.1 * k, 1e-12);
  }
}

TEST(RollPitchYaw, JacobianMatchesFiniteDifferences) {
  const Eigen::Matrix3d R = ExpMat<double>(Eigen::Vector3d(0.3, -0.5, 2.0));
  const Eigen::Matrix3d J = RollPitchYawJacobian(R);
  for (int k = 0; k < 3; ++k) {
    const double h = 1e-6;
    const Eigen::Vector3d d = (RollPitchYaw(R * ExpMat<double>(h * Eigen::Vector3d::Unit(k))) -
                               RollPitchYaw(R * ExpMat<double>(-h * Eigen::Vector3d::Unit(k)))) /
                              (2 * h);
    EXPECT_LT((d - J.col(k)).norm(), 1e-6) << "column " << k << ": " << d.transpose() << " vs " << J.col(k).transpose();
  }
  const Eigen::Vector3d rpy(0.1, -0.2, 0.3);
  const Eigen::Matrix3d Rz =
      (Eigen::AngleAxisd(rpy[2], Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(rpy[1], Eigen::Vector3d::UnitY()) *
       Eigen::AngleAxisd(rpy[0], Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  EXPECT_LT((RollPitchYaw(Rz) - rpy).norm(), 1e-12);
}

TEST_F(CompareTest, MissingGnuplotStillWritesDataAndScriptsAndSaysSo) {
  CompareOptions o = Options();
  o.variants.resize(1);
  o.plots.gnuplot = "/nonexistent/gnuplot";
  const CompareResult r = Compare(sim_->config, sim_->log, o, dir_ / "cmp");
  EXPECT_TRUE(r.plots.attempted);
  EXPECT_FALSE(r.plots.rendered);
  EXPECT_NE(r.plots.message.find("gnuplot was not found"), std::string::npos) << r.plots.message;
  EXPECT_NE(r.plots.message.find("gnuplot-nox"), std::string::npos) << r.plots.message;
  EXPECT_NE(r.plots.message.find((dir_ / "cmp" / "plots").string()), std::string::npos) << r.plots.message;
  for (const auto& s : r.plots.scripts) EXPECT_TRUE(fs::exists(dir_ / "cmp" / "plots" / s)) << s;
  EXPECT_TRUE(fs::exists(dir_ / "cmp" / "plots" / "ekf_drag.dat"));
  EXPECT_NE(test::ReadFile(dir_ / "cmp" / "report.md").find("Plots were not rendered: gnuplot was not found"),
            std::string::npos);
}

TEST_F(CompareTest, AFailingVariantIsReportedAndTheOthersRun) {
  CompareOptions o = Options();
  o.variants = {DefaultVariants()[0], {"mystery", "kalman", ProcessModelKind::kDrag, true}};
  o.plots.enabled = false;
  const CompareResult r = Compare(sim_->config, sim_->log, o, dir_ / "cmp");
  ASSERT_EQ(r.variants.size(), 2u);
  EXPECT_TRUE(r.variants[0].ok());
  EXPECT_NE(r.variants[1].error.find("unknown estimator 'kalman'; this build knows: ekf"), std::string::npos)
      << r.variants[1].error;
  const json::Value m = json::ReadFile(dir_ / "cmp" / "metrics.json");
  EXPECT_NE(m.at("mystery").at("error").get<std::string>().find("kalman"), std::string::npos);
  const std::string report = test::ReadFile(dir_ / "cmp" / "report.md");
  EXPECT_NE(report.find("| mystery | failed |"), std::string::npos) << report;
  EXPECT_NE(report.find("**mystery failed:** unknown estimator"), std::string::npos) << report;
}

TEST_F(CompareTest, RefusesToReplaceAFolderThatIsNotAComparison) {
  test::WriteFile(dir_ / "mine" / "precious.txt", "keep me");
  CompareOptions o = Options();
  o.variants.resize(1);
  try {
    Compare(sim_->config, sim_->log, o, dir_ / "mine");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("refusing to replace it"), std::string::npos) << e.what();
  }
  EXPECT_EQ(test::ReadFile(dir_ / "mine" / "precious.txt"), "keep me");
  // A previous comparison is replaced.
  o.plots.enabled = false;
  Compare(sim_->config, sim_->log, o, dir_ / "cmp");
  test::WriteFile(dir_ / "cmp" / "stale.txt", "old");
  Compare(sim_->config, sim_->log, o, dir_ / "cmp/");
  EXPECT_FALSE(fs::exists(dir_ / "cmp" / "stale.txt"));
  EXPECT_TRUE(fs::exists(dir_ / "cmp" / "metrics.json"));
}

TEST_F(CompareTest, RefusesALogWithoutGroundTruth) {
  FlightLog log = sim_->log;
  log.ground_truth.clear();
  try {
    Compare(sim_->config, log, Options(), dir_ / "cmp");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/simulated/flight: no ground truth"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(dir_ / "cmp"));
}

TEST(MakeEstimator, KnowsTheEkfAndNamesTheKnownOnes) {
  const Config c;
  EXPECT_EQ(MakeEstimator("ekf", c)->Name(), "ekf");
  try {
    MakeEstimator("kalman", c);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown estimator 'kalman'"), std::string::npos) << e.what();
  }
  const auto known = KnownEstimators();
  EXPECT_EQ(known.front(), "ekf");
  for (const auto& v : DefaultVariants())
    EXPECT_NE(std::find(known.begin(), known.end(), v.estimator), known.end()) << v.name;
}

}  // namespace
}  // namespace vif
