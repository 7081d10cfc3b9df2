// The flight simulator: what it writes reads back exactly, and its IMU, features and
// ground truth agree with the models they are generated from.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <memory>

#include "support/test_support.h"
#include "vif/core/camera.h"
#include "vif/core/config.h"
#include "vif/core/error.h"
#include "vif/io/euroc.h"
#include "vif/sim/quadrotor.h"
#include "vif/sim/reference.h"
#include "vif/sim/simulator.h"

namespace vif {
namespace {

namespace fs = std::filesystem;

constexpr double kFlightSeconds = 15.0;

/// The default (AR.Drone) rig flying the aggressive flight for kFlightSeconds.
Config FlightConfig() {
  Config c;
  c.sim.duration_s = kFlightSeconds;
  c.sim.seed = 7;
  return c;
}

/// One simulated flight, written once and read back, shared by the tests below.
struct Flight {
  test::TempDir dir;
  sim::Simulation sim;
  FlightLog read;
};

const Flight& SharedFlight() {
  static const std::unique_ptr<Flight> flight = [] {
    auto f = std::make_unique<Flight>();
    f->sim = sim::Simulate(FlightConfig());
    sim::WriteSimulation(f->sim, f->dir / "flight");
    f->read = ReadFlightLog(f->dir / "flight");
    return f;
  }();
  return *flight;
}

/// Map from stamp to ground-truth state.
std::map<int64_t, GroundTruthState> ByStamp(const std::vector<GroundTruthState>& gt) {
  std::map<int64_t, GroundTruthState> m;
  for (const auto& s : gt) m[s.t_ns] = s;
  return m;
}

void ExpectSameBytes(const fs::path& a, const fs::path& b) {
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(a))
    if (e.is_regular_file()) files.push_back(fs::relative(e.path(), a));
  ASSERT_GE(files.size(), 8u);
  for (const fs::path& f : files) {
    ASSERT_TRUE(fs::exists(b / f)) << f;
    EXPECT_TRUE(test::ReadFile(a / f) == test::ReadFile(b / f)) << f << " differs";
  }
}

/// Central-difference derivative of `g` at t.
template <typename F>
auto Derivative(const F& g, double t, double h = 1e-4) {
  return ((g(t + h) - g(t - h)) / (2 * h)).eval();
}

void ExpectFlatDerivativesConsistent(const sim::Reference& ref, double t) {
  const sim::FlatOutput f = ref.Evaluate(t);
  const auto at = [&](double s) { return ref.Evaluate(s); };
  EXPECT_LT((Derivative([&](double s) { return at(s).p_W; }, t) - f.v_W).norm(), 1e-6) << t;
  EXPECT_LT((Derivative([&](double s) { return at(s).v_W; }, t) - f.a_W).norm(), 1e-5) << t;
  EXPECT_LT((Derivative([&](double s) { return at(s).a_W; }, t) - f.j_W).norm(), 1e-4) << t;
  EXPECT_LT((Derivative([&](double s) { return at(s).j_W; }, t) - f.s_W).norm(), 1e-3) << t;
  const auto yaw = [&](double s) { return Eigen::Matrix<double, 1, 1>(at(s).yaw); };
  const auto yaw_rate = [&](double s) { return Eigen::Matrix<double, 1, 1>(at(s).yaw_rate); };
  EXPECT_NEAR(Derivative(yaw, t)(0), f.yaw_rate, 1e-6) << t;
  EXPECT_NEAR(Derivative(yaw_rate, t)(0), f.yaw_acc, 1e-5) << t;
}

TEST(SimulatorReference, AggressiveFlatOutputsAreConsistentDerivatives) {
  const sim::Box room{Eigen::Vector3d(-2, -2, -1.5), Eigen::Vector3d(2, 2, 1.5)};
  const sim::AggressiveIndoorReference ref(room, 60.0);
  // Hover, inside the C^4 fade-in, and in full flight.
  EXPECT_EQ(ref.Evaluate(1.0).p_W, Eigen::Vector3d::Zero());
  EXPECT_EQ(ref.Evaluate(1.0).v_W, Eigen::Vector3d::Zero());
  for (double t : {0.7, 1.6, 2.4, 3.9, 7.3, 21.1, 44.4}) ExpectFlatDerivativesConsistent(ref, t);
  double max_a = 0;
  for (double t = 0; t < 60; t += 0.01) {
    const sim::FlatOutput f = ref.Evaluate(t);
    EXPECT_GT(room.Margin(f.p_W), 0.59) << t;
    max_a = std::max(max_a, f.a_W.norm());
  }
  EXPECT_GT(max_a, 9.81);
}

TEST(SimulatorReference, SplineFitIsSmoothAndFollowsThePoses) {
  std::vector<TrajectoryPose> poses;
  for (int i = 0; i <= 1000; ++i) {
    TrajectoryPose p;
    p.t_s = 5.0 + 0.01 * i;
    p.p = Eigen::Vector3d(std::sin(p.t_s), std::cos(0.5 * p.t_s), 0.1 * p.t_s);
    p.q = Eigen::AngleAxisd(0.2 * p.t_s, Eigen::Vector3d::UnitZ());
    poses.push_back(p);
  }
  const sim::SplineReference ref(poses, Eigen::Quaterniond::Identity(), "poses");
  EXPECT_NEAR(ref.duration(), 10.0, 1e-9);
  EXPECT_LT(ref.fit_rms_m(), 1e-3);
  for (double t : {0.05, 1.0, 3.33, 5.01, 9.9}) {
    ExpectFlatDerivativesConsistent(ref, t);
    const double ts = 5.0 + t;
    EXPECT_LT((ref.Evaluate(t).p_W - Eigen::Vector3d(std::sin(ts), std::cos(0.5 * ts), 0.1 * ts)).norm(), 2e-3);
    EXPECT_NEAR(ref.Evaluate(t).yaw, 0.2 * ts, 1e-3);
  }
  poses.resize(5);
  EXPECT_THROW(sim::SplineReference(poses, Eigen::Quaterniond::Identity(), "poses"), InputError);
}

TEST(SimulatorDynamics, Rk4MatchesClosedFormSolutions) {
  // Level, thrust = g, sideways velocity: v_x = v0 exp(-k1 t), no vertical motion.
  sim::RigidBodyState x;
  x.v_W = Eigen::Vector3d(2.0, 0.0, 0.0);
  sim::ControlInput u;
  const double k1 = 0.4;
  for (int i = 0; i < 1000; ++i) x = sim::Rk4Step(x, u, k1, 1e-3);
  EXPECT_NEAR(x.v_W.x(), 2.0 * std::exp(-k1), 1e-12);
  EXPECT_NEAR(x.p_W_B.x(), 2.0 * (1 - std::exp(-k1)) / k1, 1e-12);
  EXPECT_NEAR(x.p_W_B.z(), 0.0, 1e-12);
  // Constant body rate: q(t) = q0 Exp(w t); vertical thrust surplus gives v_z = (c - g) t.
  sim::RigidBodyState y;
  y.w_B = Eigen::Vector3d(0.0, 0.0, 1.3);
  u.thrust = 11.81;
  for (int i = 0; i < 1000; ++i) y = sim::Rk4Step(y, u, k1, 1e-3);
  EXPECT_LT((y.q_W_B.coeffs() - ExpQuat<double>(Eigen::Vector3d(0, 0, 1.3)).coeffs()).norm(), 1e-12);
  EXPECT_NEAR(y.v_W.z(), 2.0, 1e-12);
  EXPECT_NEAR(y.p_W_B.z(), 1.0, 1e-12);
}

TEST(Simulator, WrittenFolderReadsBackBitExactly) {
  const Flight& f = SharedFlight();
  const FlightLog& w = f.sim.log;
  const FlightLog& r = f.read;
  ASSERT_EQ(r.imu.size(), w.imu.size());
  ASSERT_EQ(w.imu.size(), static_cast<size_t>(kFlightSeconds * 200) + 1);
  for (size_t i = 0; i < w.imu.size(); ++i) {
    ASSERT_EQ(r.imu[i].t_ns, w.imu[i].t_ns);
    ASSERT_EQ(r.imu[i].w_I, w.imu[i].w_I) << i;
    ASSERT_EQ(r.imu[i].a_I, w.imu[i].a_I) << i;
  }
  ASSERT_EQ(r.ground_truth.size(), w.ground_truth.size());
  for (size_t i = 0; i < w.ground_truth.size(); ++i) {
    const auto &a = r.ground_truth[i], &b = w.ground_truth[i];
    ASSERT_EQ(a.t_ns, b.t_ns);
    ASSERT_EQ(a.p_W_I, b.p_W_I);
    // The reader normalises quaternions; the writer's are unit to rounding.
    ASSERT_LT((a.q_W_I.coeffs() - b.q_W_I.coeffs()).norm(), 1e-15);
    ASSERT_EQ(a.v_W, b.v_W);
    ASSERT_EQ(a.b_g, b.b_g);
    ASSERT_EQ(a.b_a, b.b_a);
  }
  ASSERT_EQ(r.images.size(), w.images.size());
  ASSERT_GT(w.images.size(), 90u);
  for (size_t i = 0; i < w.images.size(); ++i) {
    EXPECT_EQ(r.images[i].t_ns, w.images[i].t_ns);
    EXPECT_EQ(r.images[i].file, std::to_string(w.images[i].t_ns) + ".png");
  }
  ASSERT_EQ(r.features.size(), w.features.size());
  for (size_t i = 0; i < w.features.size(); ++i) {
    ASSERT_EQ(r.features[i].t_ns, w.features[i].t_ns);
    ASSERT_EQ(r.features[i].observations.size(), w.features[i].observations.size());
    for (size_t j = 0; j < w.features[i].observations.size(); ++j) {
      EXPECT_EQ(r.features[i].observations[j].id, w.features[i].observations[j].id);
      EXPECT_EQ(r.features[i].observations[j].uv, w.features[i].observations[j].uv);
    }
  }
  ASSERT_EQ(r.landmarks.size(), w.landmarks.size());
  for (size_t i = 0; i < w.landmarks.size(); ++i) {
    EXPECT_EQ(r.landmarks[i].id, static_cast<int64_t>(i));
    EXPECT_EQ(r.landmarks[i].p_W, w.landmarks[i].p_W);
  }

  // The effective config and the sensor files.
  const Config back = LoadConfig(f.dir / "flight/sim_config.yaml");
  EXPECT_EQ(back.sim.k1, f.sim.config.sim.k1);
  EXPECT_EQ(back.sim.seed, 7u);
  EXPECT_EQ(back.camera.rate_hz, 200.0 / 29.0);  // 7 Hz snapped to every 29th IMU stamp
  const ImuSensorInfo imu = ReadImuSensorYaml(f.dir / "flight/mav0/imu0/sensor.yaml");
  EXPECT_EQ(imu.rate_hz, 200.0);
  EXPECT_EQ(imu.gyro_noise_density, f.sim.config.imu.gyro_noise_density);
  EXPECT_EQ(imu.accel_random_walk, f.sim.config.imu.accel_random_walk);
  const CameraSensorInfo cam = ReadCameraSensorYaml(f.dir / "flight/mav0/cam0/sensor.yaml");
  EXPECT_EQ(cam.intrinsics.width, 320);
  EXPECT_EQ(cam.intrinsics.fx, f.sim.config.camera.intrinsics.fx);
  EXPECT_EQ(cam.intrinsics.k, f.sim.config.camera.intrinsics.k);
  EXPECT_LT((cam.T_B_S.linear() - f.sim.config.camera.q_B_C.toRotationMatrix()).norm(), 1e-15);
}

TEST(Simulator, AggressiveFlightStatistics) {
  const Flight& f = SharedFlight();
  const sim::SimulationStats& s = f.sim.stats;
  std::cout << "max accel " << s.max_accel_g << " g, specific force " << s.max_specific_force_g << " g, max rate "
            << s.max_rate_deg_s << " deg/s, max speed " << s.max_speed_m_s << " m/s, tracking error "
            << s.max_tracking_error_m << " m, camera margin " << s.min_camera_margin_m << " m, features/image "
            << s.mean_features_per_image << " (min " << s.min_features_per_image << ")\n";
  EXPECT_GT(s.max_accel_g, 1.0);
  EXPECT_LT(s.max_accel_g, 2.5);
  EXPECT_GE(s.max_rate_deg_s, 30.0);
  EXPECT_LT(s.max_tracking_error_m, 0.1);
  // At the default 2 landmarks/m² a frame close to a wall can see fewer than 10.
  size_t few = 0;
  for (const FeatureFrame& frame : f.read.features) few += frame.observations.size() < 10;
  EXPECT_LE(few, f.read.features.size() / 50) << few << " images with fewer than 10 features";
  EXPECT_GE(s.min_features_per_image, 5u);
  EXPECT_GE(s.mean_features_per_image, 25.0);

  // From the written ground truth: the camera stays inside the 4x4x3 m room with margin.
  const Config& c = f.sim.config;
  const sim::Box room{-0.5 * c.sim.room_size_m, 0.5 * c.sim.room_size_m};
  double min_margin = 1e9, max_accel = 0;
  for (size_t i = 0; i < f.read.ground_truth.size(); ++i) {
    const auto& g = f.read.ground_truth[i];
    const sim::CameraPose cp = sim::CameraPoseOf(c.camera, g.p_W_I, g.q_W_I * c.imu.q_B_I.conjugate());
    min_margin = std::min(min_margin, room.Margin(cp.p_W_C));
    if (i > 0) max_accel = std::max(max_accel, (g.v_W - f.read.ground_truth[i - 1].v_W).norm() / 0.005);
  }
  EXPECT_GT(min_margin, 0.3);
  EXPECT_NEAR(max_accel / 9.81, s.max_accel_g, 0.05);

  // The first 1.5 s are a still hover: the gyro reads its bias, the accelerometer 1 g up.
  for (const ImuSample& m : f.read.imu) {
    if (m.t_ns > 1'400'000'000) break;
    EXPECT_LT((m.w_I - c.sim.initial_gyro_bias).norm(), 0.02);
    EXPECT_LT((m.a_I - Eigen::Vector3d(0, 0, 9.81)).norm(), 0.2);
  }
}

TEST(Simulator, DragRegressionRecoversK1) {
  const Flight& f = SharedFlight();
  const Config& c = f.sim.config;
  const auto gt = ByStamp(f.read.ground_truth);
  const Eigen::Matrix3d R_B_I = c.imu.q_B_I.toRotationMatrix();
  double av = 0, vv = 0;
  for (const ImuSample& m : f.read.imu) {
    const GroundTruthState& g = gt.at(m.t_ns);
    const Eigen::Vector3d a_B = R_B_I * (m.a_I - g.b_a);
    const Eigen::Quaterniond q_W_B = g.q_W_I * c.imu.q_B_I.conjugate();
    const Eigen::Vector3d v_B = q_W_B.conjugate() * g.v_W;
    av += a_B.x() * v_B.x() + a_B.y() * v_B.y();
    vv += v_B.x() * v_B.x() + v_B.y() * v_B.y();
  }
  const double k1 = -av / vv;
  const double rel = std::abs(k1 - c.sim.k1) / c.sim.k1;
  std::cout << "k1 regression " << k1 << " (true " << c.sim.k1 << ", error " << 100 * rel << " %)\n";
  EXPECT_LT(rel, 0.02);
}

TEST(Simulator, FeaturesReprojectWithinPixelNoise) {
  const Flight& f = SharedFlight();
  const Config& c = f.sim.config;
  const auto gt = ByStamp(f.read.ground_truth);
  std::map<int64_t, Eigen::Vector3d> landmarks;
  for (const Landmark& l : f.read.landmarks) landmarks[l.id] = l.p_W;
  double sum2 = 0;
  size_t n = 0;
  for (const FeatureFrame& frame : f.read.features) {
    const GroundTruthState& g = gt.at(frame.t_ns);
    const sim::CameraPose cp = sim::CameraPoseOf(c.camera, g.p_W_I, g.q_W_I * c.imu.q_B_I.conjugate());
    for (const FeatureObservation& o : frame.observations) {
      const Eigen::Vector3d h_C = cp.q_W_C.conjugate() * (landmarks.at(o.id) - cp.p_W_C);
      Eigen::Vector2d uv;
      ASSERT_TRUE(Project<double>(c.camera.intrinsics, h_C, &uv));
      sum2 += (uv - o.uv).squaredNorm();
      n += 2;
    }
  }
  const double rms = std::sqrt(sum2 / static_cast<double>(n));
  std::cout << "pixel RMS per axis " << rms << " px over " << n / 2 << " observations (sigma " << c.sim.pixel_noise_px
            << ")\n";
  EXPECT_LT(rms, 1.2 * c.sim.pixel_noise_px);
  EXPECT_GT(rms, 0.8 * c.sim.pixel_noise_px);
}

TEST(Simulator, GyroMatchesGroundTruthRatesWithinNoise) {
  const Flight& f = SharedFlight();
  const Config& c = f.sim.config;
  const auto& imu = f.read.imu;
  const auto& gt = f.read.ground_truth;
  ASSERT_EQ(imu.size(), gt.size());
  const double dt = 0.005;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero(), sum2 = Eigen::Vector3d::Zero();
  const size_t n = imu.size() - 1;
  for (size_t k = 0; k < n; ++k) {
    // Mean rate over [t_k, t_k+1] in I from the orientation difference, against the
    // mean of the two gyro samples minus the true bias.
    const Eigen::Vector3d w_I = LogQuat<double>(gt[k].q_W_I.conjugate() * gt[k + 1].q_W_I) / dt;
    const Eigen::Vector3d r = 0.5 * (imu[k].w_I + imu[k + 1].w_I) - 0.5 * (gt[k].b_g + gt[k + 1].b_g) - w_I;
    sum += r;
    sum2 += r.cwiseProduct(r);
  }
  const Eigen::Vector3d mean = sum / static_cast<double>(n);
  const Eigen::Vector3d std = (sum2 / static_cast<double>(n) - mean.cwiseProduct(mean)).cwiseSqrt();
  const double sigma = c.imu.gyro_noise_density / std::sqrt(dt) / std::sqrt(2.0);
  std::cout << "gyro - GT rate: mean " << mean.transpose() << ", std " << std.transpose() << " (expected " << sigma
            << ")\n";
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(std[i], sigma, 0.15 * sigma) << "axis " << i;
    EXPECT_LT(std::abs(mean[i]), 5 * sigma / std::sqrt(static_cast<double>(n))) << "axis " << i;
  }
}

TEST(Simulator, SameSeedGivesIdenticalBytesAndOtherSeedsDiffer) {
  Config c = FlightConfig();
  c.sim.duration_s = 4.0;
  test::TempDir dir;
  sim::WriteSimulation(sim::Simulate(c), dir / "a");
  sim::WriteSimulation(sim::Simulate(c), dir / "b");
  ExpectSameBytes(dir / "a", dir / "b");
  c.sim.seed = 8;
  sim::WriteSimulation(sim::Simulate(c), dir / "c");
  EXPECT_NE(test::ReadFile(dir / "a/mav0/imu0/data.csv"), test::ReadFile(dir / "c/mav0/imu0/data.csv"));
}

TEST(Simulator, OutliersAreTheConfiguredFraction) {
  Config c = FlightConfig();
  c.sim.duration_s = 5.0;
  c.sim.outlier_fraction = 0.2;
  const sim::Simulation s = sim::Simulate(c);
  std::map<int64_t, Eigen::Vector3d> landmarks;
  for (const Landmark& l : s.log.landmarks) landmarks[l.id] = l.p_W;
  const auto gt = ByStamp(s.log.ground_truth);
  size_t far = 0, n = 0;
  for (const FeatureFrame& frame : s.log.features) {
    const GroundTruthState& g = gt.at(frame.t_ns);
    const sim::CameraPose cp = sim::CameraPoseOf(c.camera, g.p_W_I, g.q_W_I * c.imu.q_B_I.conjugate());
    for (const FeatureObservation& o : frame.observations) {
      Eigen::Vector2d uv;
      ASSERT_TRUE(
          Project<double>(c.camera.intrinsics, (cp.q_W_C.conjugate() * (landmarks.at(o.id) - cp.p_W_C)).eval(), &uv));
      far += (uv - o.uv).norm() > 5 * c.sim.pixel_noise_px;
      ++n;
    }
  }
  const double fraction = static_cast<double>(far) / static_cast<double>(n);
  // Binomial over ~1,700 observations: σ ≈ 0.01, so ±4σ; an outlier can also land near
  // the true pixel by chance.
  EXPECT_GT(fraction, 0.16);
  EXPECT_LT(fraction, 0.24);
}

TEST(Simulator, ReplayTracksARecordedTrajectory) {
  // A recorded-looking trajectory: a slow figure eight with yaw, IMU frame = body.
  test::TempDir dir;
  std::string tum = "# t x y z qx qy qz qw\n";
  for (int i = 0; i <= 2000; ++i) {
    const double t = 100.0 + 0.005 * i;
    const double yaw = 0.3 * std::sin(0.5 * t);
    const Eigen::Quaterniond q(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
    char line[256];
    std::snprintf(line, sizeof line, "%.5f %.6f %.6f %.6f %.9f %.9f %.9f %.9f\n", t, 1.0 * std::sin(0.8 * t),
                  0.5 * std::sin(1.6 * t), 1.0 + 0.2 * std::cos(0.7 * t), q.x(), q.y(), q.z(), q.w());
    tum += line;
  }
  test::WriteFile(dir / "traj.txt", tum);
  Config c = FlightConfig();
  c.sim.trajectory = "replay";
  c.sim.replay_file = dir / "traj.txt";
  c.sim.duration_s = 100.0;  // capped by the trajectory's 10 s
  const sim::Simulation s = sim::Simulate(c);
  EXPECT_EQ(s.log.imu.front().t_ns, 100'000'000'000);
  EXPECT_EQ(s.log.imu.size(), 2001u);
  EXPECT_LT(s.stats.replay_fit_rms_m, 1e-3);
  double worst = 0;
  for (const GroundTruthState& g : s.log.ground_truth) {
    const double t = static_cast<double>(g.t_ns) * 1e-9;
    const Eigen::Vector3d p(1.0 * std::sin(0.8 * t), 0.5 * std::sin(1.6 * t), 1.0 + 0.2 * std::cos(0.7 * t));
    worst = std::max(worst, (g.p_W_I - p).norm());
  }
  std::cout << "replay: worst position error " << worst << " m, fit RMS " << s.stats.replay_fit_rms_m << " m\n";
  EXPECT_LT(worst, 0.02);
  EXPECT_GT(s.stats.images, 60u);
}

TEST(Simulator, RefusesToReplaceAFolderThatIsNotALog) {
  test::TempDir dir;
  fs::create_directories(dir / "precious");
  test::WriteFile(dir / "precious/thesis.tex", "keep me");
  Config c = FlightConfig();
  c.sim.duration_s = 1.0;
  const sim::Simulation s = sim::Simulate(c);
  EXPECT_THROW(sim::WriteSimulation(s, dir / "precious"), InputError);
  EXPECT_EQ(test::ReadFile(dir / "precious/thesis.tex"), "keep me");
  // A previous simulation is replaced as a whole, and no temporary folder is left.
  sim::WriteSimulation(s, dir / "log");
  test::WriteFile(dir / "log/stale.txt", "old");
  sim::WriteSimulation(s, dir / "log");
  EXPECT_FALSE(fs::exists(dir / "log/stale.txt"));
  EXPECT_TRUE(fs::exists(dir / "log/mav0/imu0/data.csv"));
  size_t entries = 0;
  for (const auto& e : fs::directory_iterator(dir.path())) entries += e.is_directory();
  EXPECT_EQ(entries, 2u);  // precious and log
}

TEST(Simulator, InconsistentRatesAreConfigErrors) {
  Config c = FlightConfig();
  c.sim.integration_rate_hz = 900;  // not a multiple of 200 Hz
  EXPECT_THROW(sim::Simulate(c), ConfigError);
  c = FlightConfig();
  c.sim.trajectory = "loop";
  try {
    sim::Simulate(c);
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("sim.trajectory"), std::string::npos) << e.what();
  }
}

TEST(SimulatorCli, BadFlagsAreUsageErrors) {
  test::TempDir dir;
  const std::string out = (dir / "o").string();
  EXPECT_EQ(test::RunVif("simulate --bogus --out " + out).exit_status, 2);
  EXPECT_EQ(test::RunVif("simulate").exit_status, 2);  // no --out
  const auto r = test::RunVif("simulate --out " + out + " --seed abc");
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.output.find("--seed"), std::string::npos) << r.output;
  EXPECT_EQ(test::RunVif("simulate --out " + out + " --duration -3").exit_status, 2);
  EXPECT_EQ(test::RunVif("simulate --out " + out + " --replay a.txt --from-log b").exit_status, 2);
  EXPECT_FALSE(fs::exists(dir / "o"));
}

TEST(SimulatorCli, MissingLogFolderIsBadInputNamingIt) {
  test::TempDir dir;
  const std::string missing = (dir / "no_such_log").string();
  const auto r = test::RunVif("simulate --from-log " + missing + " --out " + (dir / "o").string());
  EXPECT_EQ(r.exit_status, 1);
  EXPECT_NE(r.output.find(missing), std::string::npos) << r.output;
}

TEST(SimulatorCli, WritesAFlightAndHelpHasExamples) {
  test::TempDir dir;
  const auto r = test::RunVif("simulate --out " + (dir / "o").string() + " --duration 3 --seed 2");
  ASSERT_EQ(r.exit_status, 0) << r.output;
  EXPECT_NE(r.output.find("max rate"), std::string::npos) << r.output;
  EXPECT_EQ(ReadFlightLog(dir / "o").imu.size(), 601u);
  const auto h = test::RunVif("simulate --help");
  EXPECT_EQ(h.exit_status, 0);
  EXPECT_NE(h.output.find("Examples"), std::string::npos);
}

TEST(SimulatorCli, DurationOutsideItsBoundsIsAUsageError) {
  test::TempDir dir;
  for (const char* d : {"1e9", "0.001"}) {
    const auto r = test::RunVif("simulate --out " + (dir / "o").string() + " --duration " + d);
    EXPECT_EQ(r.exit_status, 2) << d << ": " << r.output;
    EXPECT_NE(r.output.find("--duration must lie in [init.static_window_s = 1, 7200] s"), std::string::npos)
        << r.output;
    EXPECT_FALSE(fs::exists(dir / "o"));
  }
}

TEST(SimulatorCli, ReplayOfADeviceIsRefused) {
  test::TempDir dir;
  const auto r = test::RunVif("simulate --out " + (dir / "o").string() + " --replay /dev/null");
  EXPECT_EQ(r.exit_status, 1) << r.output;
  EXPECT_NE(r.output.find("/dev/null: not a regular file"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "o"));
}

// ---- real data (LABELS realdata) ----

/// The rig for EuRoC: config/euroc.yaml when present, the defaults otherwise.
Config EurocConfig(const fs::path& log) {
  const fs::path file = test::SourceDir() / "config/euroc.yaml";
  return fs::exists(file) ? LoadConfig(file, log) : Config{};
}

TEST(RealDataSimulator, FromLogKeepsRealImuAndAddsVision) {
  VIF_REQUIRE_DATA_PATH("euroc/V1_01_easy");
  const fs::path log = test::DataDir() / "euroc/V1_01_easy";
  const FlightLog real = ReadFlightLog(log);
  sim::SimulationRequest request;
  request.from_log = log;
  const Config c = EurocConfig(log);
  test::TempDir dir;
  const sim::Simulation s = sim::Simulate(c, request);
  sim::WriteSimulation(s, dir / "a");
  const FlightLog back = ReadFlightLog(dir / "a");
  ASSERT_EQ(back.imu.size(), real.imu.size());
  for (size_t i = 0; i < real.imu.size(); ++i) {
    ASSERT_EQ(back.imu[i].t_ns, real.imu[i].t_ns);
    ASSERT_EQ(back.imu[i].w_I, real.imu[i].w_I) << i;
    ASSERT_EQ(back.imu[i].a_I, real.imu[i].a_I) << i;
  }
  ASSERT_EQ(back.ground_truth.size(), real.ground_truth.size());
  for (size_t i = 0; i < real.ground_truth.size(); ++i)
    ASSERT_EQ(back.ground_truth[i].p_W_I, real.ground_truth[i].p_W_I) << i;
  ASSERT_GT(back.features.size(), 1000u);
  EXPECT_EQ(back.images.size(), back.features.size());
  std::cout << "from-log: " << back.features.size() << " images, " << back.landmarks.size() << " landmarks, mean "
            << s.stats.mean_features_per_image << " features/image, min " << s.stats.min_features_per_image << "\n";
  EXPECT_GE(s.stats.mean_features_per_image, 10.0);
  EXPECT_EQ(test::ReadFile(dir / "a/mav0/imu0/sensor.yaml"), test::ReadFile(log / "mav0/imu0/sensor.yaml"));

  // Reprojection through the interpolated ground truth.
  std::map<int64_t, Eigen::Vector3d> landmarks;
  for (const Landmark& l : back.landmarks) landmarks[l.id] = l.p_W;
  double sum2 = 0;
  size_t n = 0;
  for (size_t i = 0; i < back.features.size(); i += 50) {
    const FeatureFrame& frame = back.features[i];
    const auto g = sim::InterpolateGroundTruth(back.ground_truth, frame.t_ns);
    ASSERT_TRUE(g.has_value());
    const sim::CameraPose cp = sim::CameraPoseOf(c.camera, g->p_W_I, g->q_W_I * c.imu.q_B_I.conjugate());
    for (const FeatureObservation& o : frame.observations) {
      Eigen::Vector2d uv;
      ASSERT_TRUE(
          Project<double>(c.camera.intrinsics, (cp.q_W_C.conjugate() * (landmarks.at(o.id) - cp.p_W_C)).eval(), &uv));
      sum2 += (uv - o.uv).squaredNorm();
      n += 2;
    }
  }
  EXPECT_LT(std::sqrt(sum2 / static_cast<double>(n)), 1.2 * c.sim.pixel_noise_px);

  sim::WriteSimulation(sim::Simulate(c, request), dir / "b");
  ExpectSameBytes(dir / "a", dir / "b");
}

TEST(RealDataSimulator, FromLogCliExitsZero) {
  VIF_REQUIRE_DATA_PATH("euroc/V1_01_easy");
  test::TempDir dir;
  const auto r = test::RunVif("simulate --from-log " + (test::DataDir() / "euroc/V1_01_easy").string() + " --out " +
                              (dir / "o").string());
  ASSERT_EQ(r.exit_status, 0) << r.output;
  EXPECT_TRUE(fs::exists(dir / "o/mav0/features0/data.csv"));
  EXPECT_TRUE(fs::exists(dir / "o/sim_config.yaml"));
}

TEST(RealDataSimulator, ReplaysAnEurocGroundTruth) {
  VIF_REQUIRE_DATA_PATH("euroc/ground_truth/V2_01_easy.csv");
  const fs::path file = test::DataDir() / "euroc/ground_truth/V2_01_easy.csv";
  Config c = EurocConfig(test::DataDir() / "euroc/V1_01_easy");
  c.sim.trajectory = "replay";
  c.sim.replay_file = file;
  c.sim.duration_s = 20.0;
  const sim::Simulation s = sim::Simulate(c);
  const auto& gt = s.log.ground_truth;
  ASSERT_EQ(gt.size(), 4001u);
  std::cout << "replay V2_01: fit RMS " << s.stats.replay_fit_rms_m
            << " m, tracking error <= " << s.stats.max_tracking_error_m << " m, max accel " << s.stats.max_accel_g
            << " g\n";
  EXPECT_LT(s.stats.replay_fit_rms_m, 0.01);
  EXPECT_LT(s.stats.max_tracking_error_m, 0.05);
}

}  // namespace
}  // namespace vif
