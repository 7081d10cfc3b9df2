#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "support/test_support.h"
#include "vif/core/config.h"
#include "vif/core/error.h"
#include "vif/io/euroc.h"

namespace vif {
namespace {

namespace fs = std::filesystem;

std::vector<ConfigIssue> IssuesOf(const std::string& yaml) {
  try {
    LoadConfigFromString(yaml, "test.yaml");
  } catch (const ConfigError& e) {
    return e.issues();
  }
  ADD_FAILURE() << "no ConfigError for:\n" << yaml;
  return {};
}

bool Contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

const ConfigIssue* Find(const std::vector<ConfigIssue>& issues, const std::string& key) {
  for (const auto& i : issues) {
    if (i.key == key) return &i;
  }
  return nullptr;
}

fs::path V1() { return test::DataDir() / "euroc" / "V1_01_easy"; }

TEST(Config, DefaultsAreValidAndTheArDroneRig) {
  const Config c;
  EXPECT_TRUE(ValidateConfig(c).empty());
  EXPECT_EQ(c.camera.intrinsics.width, 320);
  EXPECT_EQ(c.camera.intrinsics.height, 240);
  EXPECT_EQ(c.imu.rate_hz, 200.0);
  EXPECT_EQ(c.camera.rate_hz, 7.0);
  // Horizontal field of view through the lens model: the image edge is at 46.5 deg.
  const CameraIntrinsics& k = c.camera.intrinsics;
  Eigen::Vector2d n;
  ASSERT_TRUE(Undistort(k, Eigen::Vector2d(k.cx - 160.0, k.cy), &n));
  EXPECT_NEAR(std::atan(-n.x()) * 180 / M_PI, 46.5, 0.1);
  // Camera looks along body x, its x axis is -y_B, its y axis is -z_B.
  const Eigen::Matrix3d R_B_C = c.camera.q_B_C.toRotationMatrix();
  EXPECT_TRUE(R_B_C.col(2).isApprox(Eigen::Vector3d::UnitX()));
  EXPECT_TRUE(R_B_C.col(0).isApprox(-Eigen::Vector3d::UnitY()));
  EXPECT_TRUE(R_B_C.col(1).isApprox(-Eigen::Vector3d::UnitZ()));
}

TEST(Config, EmptyFileGivesTheDefaults) {
  EXPECT_EQ(ConfigToYaml(LoadConfigFromString("", "empty.yaml")), ConfigToYaml(Config{}));
  EXPECT_EQ(ConfigToYaml(LoadConfigFromString("imu:\n", "empty.yaml")), ConfigToYaml(Config{}));
}

TEST(Config, ShippedArDroneFileIsExactlyTheDefaults) {
  const Config c = LoadConfig(test::SourceDir() / "config" / "ardrone_sim.yaml");
  EXPECT_EQ(ConfigToYaml(c), ConfigToYaml(Config{}));
  EXPECT_EQ(c.source_file, test::SourceDir() / "config" / "ardrone_sim.yaml");
}

TEST(Config, WriteAndReloadIsBitExact) {
  Config c;
  c.imu.gyro_noise_density = 0.1 + 0.2;
  c.imu.q_B_I = Eigen::Quaterniond(Eigen::AngleAxisd(1.0 / 3.0, Eigen::Vector3d(1, 2, 3).normalized()));
  c.camera.p_B_C = Eigen::Vector3d(1.0 / 7.0, -2e-17, 3.0e5);
  c.camera.intrinsics.distortion = Distortion::kEquidistant;
  c.camera.intrinsics.k = {{0.01, -1.0 / 300.0, 1e-300, 0}};
  c.model.kind = ProcessModelKind::kStrapdown;
  c.ekf.seed = 18446744073709551615ull;
  c.features.convert_to_euclidean = false;
  c.smoother.loss = RobustLoss::kCauchy;
  c.smoother.startup_frames = 37;
  c.sim.trajectory = "replay";
  c.sim.replay_file = "/tmp/some dir/with \"quotes\".csv";
  test::TempDir dir;
  WriteConfig(c, dir / "effective.yaml");
  const Config back = LoadConfig(dir / "effective.yaml");
  EXPECT_EQ(ConfigToYaml(back), ConfigToYaml(c));
  EXPECT_EQ(back.imu.gyro_noise_density, 0.1 + 0.2);
  EXPECT_EQ(back.imu.q_B_I.coeffs(), c.imu.q_B_I.coeffs());
  EXPECT_EQ(back.camera.p_B_C, c.camera.p_B_C);
  EXPECT_EQ(back.camera.intrinsics.k, c.camera.intrinsics.k);
  EXPECT_EQ(back.ekf.seed, c.ekf.seed);
  EXPECT_EQ(back.model.kind, ProcessModelKind::kStrapdown);
  EXPECT_EQ(back.sim.replay_file, c.sim.replay_file);
  EXPECT_FALSE(fs::exists(dir.path() / "effective.yaml.tmp"));
}

// ---------------------------------------------------------------------------------------
// Every key declared once: read, emitted and checked from the same declaration.

/// A config that differs from Config{} in every key (sim.replay_file: from
/// DefaultsWithReplayFile()), valid as a whole and key by key.
Config EveryKeyChanged() {
  Config c;
  c.imu.rate_hz = 250;
  c.imu.gyro_noise_density = 0.1 + 0.2;
  c.imu.gyro_random_walk = 3e-5;
  c.imu.accel_noise_density = 2.5e-3;
  c.imu.accel_random_walk = 1.0 / 300.0;
  c.imu.q_B_I = Eigen::Quaterniond(Eigen::AngleAxisd(1.0 / 3.0, Eigen::Vector3d(1, 2, 3).normalized()));
  c.imu.max_gap_s = 0.03;
  c.imu.max_bridged_gap_s = 2.0;
  CameraIntrinsics& k = c.camera.intrinsics;
  k.width = 330;
  k.height = 250;
  k.fx = 150.25;
  k.fy = 151.5;
  k.cx = 160.5;
  k.cy = 120.5;
  k.distortion = Distortion::kEquidistant;
  k.k = {{0.01, -1.0 / 300.0, 1e-300, 1e-5}};
  c.camera.rate_hz = 10;
  c.camera.q_B_C = c.camera.q_B_C * Eigen::Quaterniond(Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX()));
  c.camera.p_B_C = Eigen::Vector3d(1.0 / 7.0, -2e-17, 0.3);
  c.camera.pixel_sigma = 0.75;
  c.model.kind = ProcessModelKind::kStrapdown;
  c.model.k1 = 0.35;
  c.model.gravity = 9.80665;
  c.model.drag_accel_density = 0.002;
  c.model.angular_accel_density = 1.5;
  c.model.position_integration_density = 2e-4;
  c.model.attitude_integration_density = 6e-5;
  c.model.accel_xy_sigma = 0.03;
  c.model.constvel_accel_density = 2.5;
  c.features.min_tracked = 12;
  c.features.max_in_state = 25;
  c.features.max_failed_associations = 6;
  c.features.mean_depth_m = 2.5;
  c.features.min_depth_m = 0.7;
  c.features.linearity_threshold = 0.05;
  c.features.convert_to_euclidean = false;
  InitConfig& in = c.init;
  in.from_ground_truth = true;
  in.static_window_s = 1.5;
  in.static_max_gyro_std = 0.06;
  in.static_max_accel_std = 0.6;
  in.standstill_zero_velocity = true;
  in.standstill_window_s = 0.3;
  in.standstill_max_accel_change = 0.3;
  in.standstill_max_gyro_change = 0.04;
  in.standstill_sigma_v = 0.02;
  in.sigma_p = 0.02;
  in.sigma_v = 0.2;
  in.sigma_roll_pitch_deg = 3;
  in.sigma_yaw_deg = 0.2;
  in.sigma_w = 0.06;
  in.sigma_bg = 0.02;
  in.sigma_ba = 0.2;
  c.ekf.chi2_probability = 0.99;
  c.ekf.ransac = false;
  c.ekf.ransac_iterations = 25;
  c.ekf.ransac_threshold_px = 2.5;
  c.ekf.seed = 18446744073709551615ull;
  c.ekf.output_imu_rate = true;
  SmootherConfig& sm = c.smoother;
  sm.window_frames = 12;
  sm.keyframes = true;
  sm.recent_frames = 4;
  sm.keyframe_parallax_px = 12.5;
  sm.keyframe_max_interval_s = 0.75;
  sm.startup_frames = 25;
  sm.state_stride = 2;
  sm.linear_solver = ceres::SPARSE_SCHUR;
  sm.batch_linear_solver = ceres::DENSE_SCHUR;
  sm.max_iterations = 21;
  sm.function_tolerance = 2e-5;
  sm.batch_max_iterations = 51;
  sm.batch_function_tolerance = 2e-6;
  sm.startup_max_iterations = 52;
  sm.startup_function_tolerance = 3e-6;
  sm.loss = RobustLoss::kCauchy;
  sm.loss_scale_px = 2.5;
  sm.imu_gate_probability = 0.99;
  sm.vision_gate_probability = 1.0;
  sm.keep_lost_features = false;
  sm.min_tracked = 0;
  sm.max_features = 45;
  sm.batch_join_tracks = false;
  FrontendConfig& fe = c.frontend;
  fe.matcher = FrontendMatcher::kOrb;
  fe.patch_size = 9;
  fe.fast_threshold = 25;
  fe.grid_cols = 9;
  fe.grid_rows = 7;
  fe.search_sigma = 3.5;
  fe.max_search_radius_px = 45;
  fe.min_ncc = 0.75;
  fe.warp_patch = false;
  fe.orb_features = 600;
  SimConfig& sim = c.sim;
  sim.duration_s = 30;
  sim.seed = 7;
  sim.trajectory = "replay";
  sim.replay_file = "/tmp/some dir/with \"quotes\".csv";
  sim.integration_rate_hz = 2000;
  sim.k1 = 0.25;
  sim.room_size_m = {5, 4.5, 3.5};
  sim.landmark_density_per_m2 = 2.5;
  sim.pixel_noise_px = 0.6;
  sim.outlier_fraction = 0.1;
  sim.vibration_accel_std = 0.1;
  sim.vibration_gyro_std = 0.01;
  sim.initial_gyro_bias = {0.001, 0.002, 0.003};
  sim.initial_accel_bias = {0.01, 0.02, 0.03};
  sim.max_landmark_range_m = 9;
  c.limits.max_accel_m_s2 = 200;
  c.limits.max_gyro_rad_s = 40;
  c.limits.max_position_m = 500;
  c.limits.max_speed_m_s = 30;
  c.limits.pixel_margin_px = 0;
  c.limits.max_time_jump_s = 60;
  return c;
}

/// Config{} with a replay file set (valid with the aggressive trajectory), so that
/// sim.trajectory: replay alone is a valid change of it.
Config DefaultsWithReplayFile() {
  Config c;
  c.sim.replay_file = "/tmp/base.csv";
  return c;
}

/// The leaves of a YAML tree in document order: path -> value (a list in flow text).
std::vector<std::pair<std::string, std::string>> Leaves(const YAML::Node& n, const std::string& path = "") {
  std::vector<std::pair<std::string, std::string>> out;
  if (n.IsMap()) {
    for (const auto& kv : n) {
      const auto sub = Leaves(kv.second, path.empty() ? kv.first.Scalar() : path + "." + kv.first.Scalar());
      out.insert(out.end(), sub.begin(), sub.end());
    }
  } else if (n.IsSequence()) {
    std::string list;
    for (const auto& item : n) list += (list.empty() ? "[" : ", ") + item.Scalar();
    out.push_back({path, list + "]"});
  } else {
    out.push_back({path, n.Scalar()});
  }
  return out;
}

std::map<std::string, std::string> LeafMap(const Config& c) {
  const auto leaves = Leaves(YAML::Load(ConfigToYaml(c)));
  return {leaves.begin(), leaves.end()};
}

/// Sets the node at the dotted `path` under `node`.
void SetAt(YAML::Node node, const std::string& path, const YAML::Node& value) {
  const size_t dot = path.find('.');
  if (dot == std::string::npos) {
    node[path] = value;
  } else {
    SetAt(node[path.substr(0, dot)], path.substr(dot + 1), value);
  }
}

YAML::Node At(const YAML::Node& node, const std::string& path) {
  const size_t dot = path.find('.');
  if (dot == std::string::npos) return node[path];
  return At(node[path.substr(0, dot)], path.substr(dot + 1));
}

TEST(ConfigKeys, EveryDeclaredKeyIsWrittenOnceAndReadBackEqual) {
  const std::vector<std::string> declared = ConfigKeyPaths();
  EXPECT_EQ(std::set<std::string>(declared.begin(), declared.end()).size(), declared.size());
  // What ConfigToYaml writes is every declared key but the read-only spellings.
  std::vector<std::string> written;
  for (const auto& p : declared) {
    const std::string last = p.substr(p.rfind('.') + 1);
    if (last != "sensor_yaml" && last.rfind("R_", 0) != 0) written.push_back(p);
  }
  const Config c = EveryKeyChanged();
  ASSERT_TRUE(ValidateConfig(c).empty()) << ConfigError::Format(ValidateConfig(c));
  const auto leaves = Leaves(YAML::Load(ConfigToYaml(c)));
  std::vector<std::string> emitted;
  for (const auto& [path, value] : leaves) emitted.push_back(path);
  EXPECT_EQ(emitted, written);
  // The test's config changes every key, so the round trip below covers each.
  const auto defaults = LeafMap(DefaultsWithReplayFile());
  for (const auto& [path, value] : leaves) EXPECT_NE(defaults.at(path), value) << path << " is not changed";

  const Config back = LoadConfigFromString(ConfigToYaml(c), "effective.yaml");
  EXPECT_EQ(ConfigToYaml(back), ConfigToYaml(c));
  EXPECT_EQ(back.imu.gyro_noise_density, 0.1 + 0.2);
  EXPECT_EQ(back.imu.accel_random_walk, 1.0 / 300.0);
  EXPECT_EQ(back.imu.q_B_I.coeffs(), c.imu.q_B_I.coeffs());
  EXPECT_EQ(back.camera.q_B_C.coeffs(), c.camera.q_B_C.coeffs());
  EXPECT_EQ(back.camera.p_B_C, c.camera.p_B_C);
  EXPECT_EQ(back.camera.intrinsics.k, c.camera.intrinsics.k);
  EXPECT_EQ(back.ekf.seed, c.ekf.seed);
  EXPECT_EQ(back.smoother.linear_solver, ceres::SPARSE_SCHUR);
  EXPECT_EQ(back.smoother.batch_linear_solver, ceres::DENSE_SCHUR);
  EXPECT_EQ(back.smoother.loss, RobustLoss::kCauchy);
  EXPECT_EQ(back.frontend.matcher, FrontendMatcher::kOrb);
  EXPECT_EQ(back.frontend.grid_rows, 7);
  EXPECT_EQ(back.sim.replay_file, c.sim.replay_file);
  EXPECT_EQ(back.sim.room_size_m, c.sim.room_size_m);
}

// Each key given alone changes exactly that key of the effective config: none is read
// into another's field, and none is left unread.
TEST(ConfigKeys, EachKeyGivenAloneChangesOnlyItself) {
  const YAML::Node changed = YAML::Load(ConfigToYaml(EveryKeyChanged()));
  const Config base = DefaultsWithReplayFile();
  const auto before = LeafMap(base);
  for (const auto& [path, value] : Leaves(changed)) {
    YAML::Node doc = YAML::Load(ConfigToYaml(base));
    SetAt(doc, path, YAML::Clone(At(changed, path)));
    YAML::Emitter out;
    out << doc;
    Config c;
    try {
      c = LoadConfigFromString(out.c_str(), path + ".yaml");
    } catch (const std::exception& e) {
      ADD_FAILURE() << path << ": " << e.what();
      continue;
    }
    const auto after = LeafMap(c);
    for (const auto& [p, v] : after) {
      if (p == path) {
        EXPECT_EQ(v, value) << p;
      } else {
        EXPECT_EQ(v, before.at(p)) << "giving " << path << " changed " << p;
      }
    }
  }
}

TEST(Config, ThreeBadKeysAreAllReportedWithTheirLines) {
  const auto issues = IssuesOf(
      "smoother:\n"
      "  window_frames: 0\n"          // 2: out of range
      "  linear_solver: DENSE_QRR\n"  // 3: unknown solver
      "frontend:\n"
      "  colour: red\n");  // 5: unknown key
  ASSERT_EQ(issues.size(), 3u) << ConfigError::Format(issues);
  const std::vector<std::pair<std::string, std::string>> expected = {
      {"smoother.window_frames", "must be >= 1 (got 0) (line 2)"},
      {"smoother.linear_solver", "unknown linear solver 'DENSE_QRR'"},
      {"frontend.colour", "unknown key (valid here: matcher, patch_size"},
  };
  for (const auto& [key, why] : expected) {
    const ConfigIssue* i = Find(issues, key);
    ASSERT_NE(i, nullptr) << key << " missing in\n" << ConfigError::Format(issues);
    EXPECT_EQ(i->file, "test.yaml");
    EXPECT_TRUE(Contains(i->why, why)) << key << ": " << i->why;
  }
  EXPECT_TRUE(Contains(Find(issues, "smoother.linear_solver")->why, "(line 3)"));
  EXPECT_TRUE(Contains(Find(issues, "frontend.colour")->why, "(line 5)"));
}

TEST(Config, ConfigErrorsAreInputErrorsNamingTheFirstFile) {
  // One type for every bad input: a caller that catches InputError also gets a config's
  // problems, all of them, with the file of the first.
  try {
    LoadConfigFromString("smoother:\n  window_frames: 0\ncamera:\n  pixel_sigma: -1\n", "rig.yaml");
    FAIL() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "rig.yaml");
    EXPECT_EQ(e.line(), 0);
    const auto* config = dynamic_cast<const ConfigError*>(&e);
    ASSERT_NE(config, nullptr) << e.what();
    EXPECT_EQ(config->issues().size(), 2u) << e.what();
    EXPECT_EQ(std::string(e.what()), ConfigError::Format(config->issues()));
  }
}

TEST(Config, LinearSolversAreCeresNames) {
  EXPECT_EQ(LoadConfigFromString("smoother:\n  linear_solver: SPARSE_SCHUR\n", "t.yaml").smoother.linear_solver,
            ceres::SPARSE_SCHUR);
  try {
    LoadConfigFromString("smoother:\n  window_frames: 10\n  batch_linear_solver: dense_schur\n", "solver.yaml");
    FAIL() << "no ConfigError";
  } catch (const ConfigError& e) {
    ASSERT_EQ(e.issues().size(), 1u) << e.what();
    EXPECT_EQ(e.issues()[0].file, "solver.yaml");
    EXPECT_EQ(e.issues()[0].key, "smoother.batch_linear_solver");
    EXPECT_EQ(e.issues()[0].why,
              "unknown linear solver 'dense_schur' (valid: DENSE_SCHUR, SPARSE_NORMAL_CHOLESKY, SPARSE_SCHUR) "
              "(line 3)");
    EXPECT_TRUE(Contains(e.what(), "solver.yaml: smoother.batch_linear_solver: unknown linear solver")) << e.what();
  }
}

TEST(Config, ValidationCollectsEveryProblemAtOnce) {
  const std::vector<ConfigIssue> issues = IssuesOf(
      "imu:\n"
      "  gyro_noise_density: -1e-4\n"           // 2: non-positive noise
      "  R_B_I: [1, 0, 0, 0, 1, 0, 0, 0, 2]\n"  // 3: not orthonormal
      "  colour: blue\n"                        // 4: unknown key
      "camera:\n"
      "  intrinsics:\n"
      "    fx: fast\n"  // 7: wrong type
      "model:\n"
      "  kind: magic\n"  // 9: unknown enum value
      "features:\n"
      "  mean_depth_m: 1.0\n"
      "  min_depth_m: 1.5\n"  // 12: min depth >= mean depth
      "smoother:\n"
      "  loss: tukey\n");  // 14: unknown loss
  ASSERT_EQ(issues.size(), 7u) << ConfigError::Format(issues);
  const std::vector<std::pair<std::string, std::string>> expected = {
      {"imu.gyro_noise_density", "must be a finite number in (0, 1000] (got -1e-04) (line 2)"},
      {"imu.R_B_I", "not a rotation matrix"},
      {"imu.colour", "unknown key (valid here: sensor_yaml, rate_hz"},
      {"camera.intrinsics.fx", "expected a number, got 'fast' (line 7)"},
      {"model.kind", "unknown process model 'magic' (valid: drag, strapdown, constvel) (line 9)"},
      {"features.min_depth_m", "must be smaller than features.mean_depth_m = 1 (got 1.5) (line 12)"},
      {"smoother.loss", "unknown value 'tukey' (valid: huber, cauchy, none) (line 14)"},
  };
  for (const auto& [key, why] : expected) {
    const ConfigIssue* i = Find(issues, key);
    ASSERT_NE(i, nullptr) << key << " missing in\n" << ConfigError::Format(issues);
    EXPECT_EQ(i->file, "test.yaml");
    EXPECT_TRUE(Contains(i->why, why)) << key << ": " << i->why;
  }
  EXPECT_TRUE(Contains(Find(issues, "imu.R_B_I")->why, "(line 3)"));
  EXPECT_TRUE(Contains(Find(issues, "imu.colour")->why, "(line 4)"));
}

TEST(Config, MoreBadValues) {
  const auto issues = IssuesOf(
      "imu:\n  q_B_I: [0.9, 0, 0, 0]\n  max_gap_s: 0.001\n"
      "camera:\n  R_B_C: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n  q_B_C: [1, 0, 0, 0]\n  p_B_C: [1, 2]\n"
      "  intrinsics: {cx: 400, distortion: fisheye}\n"
      "ekf:\n  chi2_probability: 1.5\n  seed: -3\n  ransac: maybe\n"
      "sim:\n  trajectory: replay\n  pixel_noise_px: .nan\n"
      "bogus: 1\n");
  const std::vector<std::string> keys = {"imu.q_B_I",
                                         "imu.max_gap_s",
                                         "camera.q_B_C",
                                         "camera.p_B_C",
                                         "camera.intrinsics.cx",
                                         "camera.intrinsics.distortion",
                                         "ekf.chi2_probability",
                                         "ekf.seed",
                                         "ekf.ransac",
                                         "sim.replay_file",
                                         "sim.pixel_noise_px",
                                         "bogus"};
  EXPECT_EQ(issues.size(), keys.size()) << ConfigError::Format(issues);
  for (const auto& k : keys) EXPECT_NE(Find(issues, k), nullptr) << k << "\n" << ConfigError::Format(issues);
  EXPECT_TRUE(Contains(Find(issues, "imu.q_B_I")->why, "not a unit quaternion (|q| = 0.9)"));
  EXPECT_TRUE(Contains(Find(issues, "camera.q_B_C")->why, "give either R_B_C or q_B_C, not both"));
  EXPECT_TRUE(Contains(Find(issues, "imu.max_gap_s")->why, "larger than the sample period"));
  EXPECT_TRUE(Contains(Find(issues, "sim.pixel_noise_px")->why, "not a finite number"));
}

TEST(Config, StandstillAndSmootherValuesAreChecked) {
  const auto issues = IssuesOf(
      "init:\n  standstill_zero_velocity: sometimes\n  standstill_window_s: 0\n"
      "  standstill_max_accel_change: -1\n  standstill_max_gyro_change: 0\n  standstill_sigma_v: -0.01\n"
      "smoother:\n  imu_gate_probability: 0\n  vision_gate_probability: 1.5\n  startup_frames: -1\n"
      "  min_tracked: -2\n  max_features: -1\n  keep_lost_features: maybe\n  batch_join_tracks: 2\n");
  const std::vector<std::string> keys = {"init.standstill_zero_velocity",
                                         "init.standstill_window_s",
                                         "init.standstill_max_accel_change",
                                         "init.standstill_max_gyro_change",
                                         "init.standstill_sigma_v",
                                         "smoother.imu_gate_probability",
                                         "smoother.vision_gate_probability",
                                         "smoother.startup_frames",
                                         "smoother.min_tracked",
                                         "smoother.max_features",
                                         "smoother.keep_lost_features",
                                         "smoother.batch_join_tracks"};
  EXPECT_EQ(issues.size(), keys.size()) << ConfigError::Format(issues);
  for (const auto& k : keys) EXPECT_NE(Find(issues, k), nullptr) << k << "\n" << ConfigError::Format(issues);
  // The window's feature cap holds at least the features it tracks.
  const auto cap = IssuesOf("smoother:\n  min_tracked: 40\n  max_features: 39\n");
  ASSERT_EQ(cap.size(), 1u) << ConfigError::Format(cap);
  EXPECT_TRUE(Contains(Find(cap, "smoother.max_features")->why, "min_tracked = 40")) << ConfigError::Format(cap);
  EXPECT_EQ(
      LoadConfigFromString("smoother:\n  min_tracked: 40\n  max_features: 40\n", "test.yaml").smoother.max_features,
      40);
  // 1 is allowed: it turns the gate off.
  EXPECT_EQ(LoadConfigFromString("smoother:\n  imu_gate_probability: 1\n", "test.yaml").smoother.imu_gate_probability,
            1.0);
}

TEST(Config, PlausibilityLimitsAreReadValidatedAndEmitted) {
  const Config d;
  EXPECT_EQ(d.limits.max_accel_m_s2, 160.0);
  EXPECT_EQ(d.limits.max_gyro_rad_s, 35.0);
  EXPECT_EQ(d.limits.max_position_m, 1e4);
  EXPECT_EQ(d.limits.max_speed_m_s, 100.0);
  EXPECT_EQ(d.limits.pixel_margin_px, 100.0);
  EXPECT_EQ(d.limits.max_time_jump_s, 3600.0);
  EXPECT_EQ(d.imu.max_bridged_gap_s, 1.0);
  const Config c = LoadConfigFromString(
      "imu:\n  max_bridged_gap_s: 2.5\n"
      "limits:\n  max_accel_m_s2: 200\n  max_gyro_rad_s: 40\n  max_position_m: 500\n  max_speed_m_s: 30\n"
      "  pixel_margin_px: 0\n  max_time_jump_s: 60\n",
      "test.yaml");
  EXPECT_EQ(c.imu.max_bridged_gap_s, 2.5);
  EXPECT_EQ(c.limits.max_accel_m_s2, 200.0);
  EXPECT_EQ(c.limits.max_gyro_rad_s, 40.0);
  EXPECT_EQ(c.limits.max_position_m, 500.0);
  EXPECT_EQ(c.limits.max_speed_m_s, 30.0);
  EXPECT_EQ(c.limits.pixel_margin_px, 0.0);
  EXPECT_EQ(c.limits.max_time_jump_s, 60.0);
  const std::string yaml = ConfigToYaml(c);
  EXPECT_TRUE(Contains(yaml, "  max_bridged_gap_s: 2.5\n")) << yaml;
  EXPECT_TRUE(Contains(yaml,
                       "limits:\n  max_accel_m_s2: 200\n  max_gyro_rad_s: 40\n  max_position_m: 500\n"
                       "  max_speed_m_s: 30\n  pixel_margin_px: 0\n  max_time_jump_s: 60\n"))
      << yaml;
  EXPECT_EQ(ConfigToYaml(LoadConfigFromString(yaml, "back.yaml")), yaml);

  const auto issues = IssuesOf(
      "imu:\n  max_bridged_gap_s: 0.01\n"
      "limits:\n  max_accel_m_s2: 0\n  max_gyro_rad_s: -1\n  max_position_m: .inf\n  max_speed_m_s: 0\n"
      "  pixel_margin_px: -1\n  max_time_jump_s: 0\n  max_jerk: 3\n");
  const std::vector<std::string> keys = {"imu.max_bridged_gap_s",  "limits.max_accel_m_s2", "limits.max_gyro_rad_s",
                                         "limits.max_position_m",  "limits.max_speed_m_s",  "limits.pixel_margin_px",
                                         "limits.max_time_jump_s", "limits.max_jerk"};
  EXPECT_EQ(issues.size(), keys.size()) << ConfigError::Format(issues);
  for (const auto& k : keys) EXPECT_NE(Find(issues, k), nullptr) << k << "\n" << ConfigError::Format(issues);
  EXPECT_TRUE(
      Contains(Find(issues, "imu.max_bridged_gap_s")->why, "must be >= imu.max_gap_s = 0.02 (got 0.01) (line 2)"))
      << Find(issues, "imu.max_bridged_gap_s")->why;
  EXPECT_TRUE(Contains(Find(issues, "limits.max_gyro_rad_s")->why, "(line 5)"));
}

TEST(Config, AbsurdNoiseAndModelValuesNameTheirKey) {
  const auto issues = IssuesOf(
      "imu:\n  gyro_noise_density: 1e300\n  accel_noise_density: 1e300\n"
      "camera:\n  pixel_sigma: 1e300\n"
      "model:\n  k1: 1e200\n  gravity: 1e10\n  drag_accel_density: 1e300\n"
      "init:\n  sigma_yaw_deg: 1e5\n"
      "sim:\n  duration_s: 1e9\n  k1: 1e200\n");
  const std::vector<std::string> keys = {
      "imu.gyro_noise_density",   "imu.accel_noise_density", "camera.pixel_sigma", "model.k1", "model.gravity",
      "model.drag_accel_density", "init.sigma_yaw_deg",      "sim.duration_s",     "sim.k1"};
  EXPECT_EQ(issues.size(), keys.size()) << ConfigError::Format(issues);
  for (const auto& k : keys) EXPECT_NE(Find(issues, k), nullptr) << k << "\n" << ConfigError::Format(issues);
  EXPECT_TRUE(Contains(Find(issues, "model.k1")->why, "must be a finite number in (0, 100] (got 1e+200) (line 7)"))
      << Find(issues, "model.k1")->why;
  EXPECT_TRUE(Contains(Find(issues, "imu.gyro_noise_density")->why, "in (0, 1000] (got 1e+300) (line 2)"))
      << Find(issues, "imu.gyro_noise_density")->why;
  EXPECT_TRUE(Contains(Find(issues, "sim.duration_s")->why, "must lie in [init.static_window_s = 1, 7200] s"))
      << Find(issues, "sim.duration_s")->why;
  EXPECT_NE(Find(IssuesOf("sim:\n  duration_s: 0.001\n"), "sim.duration_s"), nullptr);
}

TEST(Config, DistortionThatFoldsOverTheImageIsRefused) {
  const auto issues = IssuesOf("camera:\n  intrinsics:\n    coefficients: [1e6, -1e6, 1e3, 1e3]\n");
  ASSERT_EQ(issues.size(), 1u) << ConfigError::Format(issues);
  EXPECT_EQ(issues[0].key, "camera.intrinsics.coefficients");
  EXPECT_TRUE(Contains(issues[0].why, "the radtan distortion is not invertible over the image")) << issues[0].why;
  EXPECT_TRUE(Contains(issues[0].why, "(line 3)")) << issues[0].why;
  // An equidistant lens that cannot reach the image corner within 89 deg.
  const auto short_lens =
      IssuesOf("camera:\n  intrinsics:\n    distortion: equidistant\n    coefficients: [0.01, -0.3333, 0, 0]\n");
  ASSERT_EQ(short_lens.size(), 1u) << ConfigError::Format(short_lens);
  EXPECT_EQ(short_lens[0].key, "camera.intrinsics.coefficients");
  // Real lenses pass: the default rig, a strong barrel radtan, a fisheye.
  EXPECT_TRUE(ValidateConfig(Config{}).empty());
  Config c;
  c.camera.intrinsics.k = {{-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05}};  // EuRoC cam0
  EXPECT_TRUE(ValidateConfig(c).empty()) << ConfigError::Format(ValidateConfig(c));
  c.camera.intrinsics.distortion = Distortion::kEquidistant;
  c.camera.intrinsics.k = {{0.1, 0.01, 0.001, 0.0001}};
  EXPECT_TRUE(ValidateConfig(c).empty()) << ConfigError::Format(ValidateConfig(c));
}

TEST(Config, DuplicateKeysAreReported) {
  const auto issues = IssuesOf("model:\n  k1: 0.3\n  k1: 0.4\n");
  ASSERT_EQ(issues.size(), 1u);
  EXPECT_EQ(issues[0].key, "model.k1");
  EXPECT_TRUE(Contains(issues[0].why, "duplicate key (first given on line 2) (line 3)")) << issues[0].why;
}

TEST(Config, YamlSyntaxErrorNamesFileAndLine) {
  try {
    LoadConfigFromString("imu:\n  rate_hz: 200\n  bad: [1, 2\n", "broken.yaml");
    FAIL() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "broken.yaml");
    EXPECT_GE(e.line(), 3);
    EXPECT_TRUE(Contains(e.what(), "YAML syntax error")) << e.what();
  }
  try {
    LoadConfig("/nonexistent/vif.yaml");
    FAIL() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_TRUE(Contains(e.what(), "/nonexistent/vif.yaml: file not found")) << e.what();
  }
}

TEST(Config, ProcessModelAndMatcherNamesRoundTrip) {
  for (const auto k : {ProcessModelKind::kDrag, ProcessModelKind::kStrapdown, ProcessModelKind::kConstVel}) {
    EXPECT_EQ(ParseProcessModelKind(ToString(k)), k);
  }
  EXPECT_THROW(ParseProcessModelKind("Drag"), InputError);
  for (const auto m : kFrontendMatchers) EXPECT_EQ(ParseFrontendMatcher(ToString(m)), m);
  EXPECT_THROW(ParseFrontendMatcher("sift"), InputError);
}

TEST(Config, LogVariableWithoutLogFolderIsAnError) {
  const auto issues = IssuesOf("camera:\n  sensor_yaml: $LOG/mav0/cam0/sensor.yaml\n");
  ASSERT_EQ(issues.size(), 1u);
  EXPECT_EQ(issues[0].key, "camera.sensor_yaml");
  EXPECT_TRUE(Contains(issues[0].why, "uses $LOG but no log folder was given")) << issues[0].why;
}

const char* kCamYaml =
    "%YAML:1.0\n"
    "sensor_type: camera\n"
    "T_BS:\n  cols: 4\n  rows: 4\n"
    "  data: [0, 0, 1, 0.1,  1, 0, 0, 0.2,  0, 1, 0, 0.3,  0, 0, 0, 1]\n"
    "rate_hz: 20\nresolution: [640, 480]\ncamera_model: pinhole\n"
    "intrinsics: [400, 401, 320, 240]\n"
    "distortion_model: equidistant\ndistortion_coefficients: [0.1, 0.01, 0.001, 0.0001]\n";

TEST(Config, RelativeSensorYamlAndOverrides) {
  test::TempDir dir;
  test::WriteFile(dir / "cam.yaml", kCamYaml);
  test::WriteFile(dir / "rig.yaml",
                  "imu:\n  q_B_I: [0, 0, 0, 1]\n"  // 180 deg about z
                  "camera:\n  sensor_yaml: cam.yaml\n  intrinsics: {fx: 390}\n");
  const Config c = LoadConfig(dir / "rig.yaml");
  const CameraIntrinsics& k = c.camera.intrinsics;
  EXPECT_EQ(k.width, 640);
  EXPECT_EQ(k.fx, 390.0);  // overridden
  EXPECT_EQ(k.fy, 401.0);  // from the sensor file
  EXPECT_EQ(k.distortion, Distortion::kEquidistant);
  EXPECT_EQ(k.k[3], 0.0001);
  EXPECT_EQ(c.camera.rate_hz, 20.0);
  // R_B_C = R_B_I R_I_C, p_B_C = R_B_I p_I_C with R_B_I = Rz(180 deg).
  Eigen::Matrix3d R_I_C;
  R_I_C << 0, 0, 1, 1, 0, 0, 0, 1, 0;
  const Eigen::Matrix3d R_B_I = Eigen::Vector3d(-1, -1, 1).asDiagonal();
  EXPECT_LT((c.camera.q_B_C.toRotationMatrix() - R_B_I * R_I_C).norm(), 1e-12);
  EXPECT_LT((c.camera.p_B_C - Eigen::Vector3d(-0.1, -0.2, 0.3)).norm(), 1e-15);
}

TEST(Config, LogVariableIsRelativeToTheWorkingDirectory) {
  test::TempDir dir;
  fs::create_directories(dir / "cfg");
  fs::create_directories(dir / "work" / "log");
  test::WriteFile(dir / "work" / "log" / "cam.yaml", kCamYaml);
  test::WriteFile(dir / "cfg" / "rig.yaml", "camera:\n  sensor_yaml: $LOG/cam.yaml\n");
  const fs::path cwd = fs::current_path();
  fs::current_path(dir / "work");
  Config c;
  try {
    c = LoadConfig(dir / "cfg" / "rig.yaml", fs::path("log"));
  } catch (const std::exception& e) {
    ADD_FAILURE() << e.what();
  }
  fs::current_path(cwd);
  EXPECT_EQ(c.camera.intrinsics.width, 640);
}

TEST(Config, BadSensorYamlIsReportedWithItsFileAndLine) {
  test::TempDir dir;
  std::string bad = kCamYaml;
  bad.replace(bad.find("rate_hz: 20"), 11, "rate_hz: fast");
  test::WriteFile(dir / "cam.yaml", bad);
  test::WriteFile(dir / "rig.yaml", "camera:\n  sensor_yaml: cam.yaml\n");
  try {
    LoadConfig(dir / "rig.yaml");
    FAIL() << "no ConfigError";
  } catch (const ConfigError& e) {
    ASSERT_EQ(e.issues().size(), 1u);
    EXPECT_EQ(e.issues()[0].key, "camera.sensor_yaml");
    EXPECT_TRUE(
        Contains(e.issues()[0].why, (dir / "cam.yaml").string() + ":7: key 'rate_hz': expected a number, got 'fast'"))
        << e.issues()[0].why;
  }
}

TEST(RealDataConfig, EurocSensorYamlsAreImported) {
  VIF_REQUIRE_DATA_PATH("euroc/V1_01_easy/mav0/cam0/sensor.yaml");
  const CameraSensorInfo cam = ReadCameraSensorYaml(V1() / "mav0" / "cam0" / "sensor.yaml");
  EXPECT_EQ(cam.intrinsics.fx, 458.654);
  EXPECT_EQ(cam.intrinsics.fy, 457.296);
  EXPECT_EQ(cam.intrinsics.cx, 367.215);
  EXPECT_EQ(cam.intrinsics.cy, 248.375);
  EXPECT_EQ(cam.intrinsics.k[0], -0.28340811);
  EXPECT_EQ(cam.intrinsics.k[3], 1.76187114e-05);
  EXPECT_EQ(cam.intrinsics.distortion, Distortion::kRadTan);
  EXPECT_EQ(cam.T_B_S.translation().x(), -0.0216401454975);
  const ImuSensorInfo imu = ReadImuSensorYaml(V1() / "mav0" / "imu0" / "sensor.yaml");
  EXPECT_EQ(imu.gyro_noise_density, 1.6968e-04);
  EXPECT_EQ(imu.accel_random_walk, 3.0e-3);
  EXPECT_TRUE(imu.T_B_S.isApprox(Eigen::Isometry3d::Identity()));
}

TEST(RealDataConfig, ShippedEurocConfigLoadsWithTheLogFolder) {
  VIF_REQUIRE_DATA_PATH("euroc/V1_01_easy");
  const Config c = LoadConfig(test::SourceDir() / "config" / "euroc.yaml", V1());
  const CameraIntrinsics& k = c.camera.intrinsics;
  EXPECT_EQ(k.width, 752);
  EXPECT_EQ(k.height, 480);
  EXPECT_EQ(k.fx, 458.654);
  EXPECT_EQ(k.fy, 457.296);
  EXPECT_EQ(k.cx, 367.215);
  EXPECT_EQ(k.cy, 248.375);
  EXPECT_EQ(c.camera.rate_hz, 20.0);
  EXPECT_EQ(c.imu.gyro_noise_density, 0.003);     // the rig file's vibration figure overrides sensor.yaml's 1.6968e-04
  EXPECT_EQ(c.imu.accel_noise_density, 2.0e-3);   // from sensor.yaml
  EXPECT_EQ(c.imu.gyro_random_walk, 1.9393e-05);  // from sensor.yaml
  EXPECT_TRUE(c.init.standstill_zero_velocity);
  EXPECT_EQ(c.model.k1, 0.2);

  // The hover specific force (mean over the flight) is along +z_B.
  const FlightLog log = ReadFlightLog(V1());
  Eigen::Vector3d a_I = Eigen::Vector3d::Zero();
  for (const auto& m : log.imu) a_I += m.a_I;
  a_I /= static_cast<double>(log.imu.size());
  const Eigen::Vector3d a_B = c.imu.q_B_I * a_I;
  EXPECT_NEAR(a_B.normalized().z(), 1.0, 1e-9);
  // The thrust axis is about 20 deg from the IMU's x axis.
  const Eigen::Vector3d z_B_in_I = c.imu.q_B_I.conjugate() * Eigen::Vector3d::UnitZ();
  EXPECT_NEAR(std::acos(z_B_in_I.x()) * 180 / M_PI, 19.8, 0.1);

  // Camera extrinsics: R_B_C = R_B_I R_I_C with cam0's T_BS = T_I_C; the camera looks
  // along body x, tilted down by about 20 deg.
  Eigen::Matrix3d R_I_C;
  R_I_C << 0.0148655429818, -0.999880929698, 0.00414029679422, 0.999557249008, 0.0149672133247, 0.025715529948,
      -0.0257744366974, 0.00375618835797, 0.999660727178;
  const Eigen::Vector3d p_I_C(-0.0216401454975, -0.064676986768, 0.00981073058949);
  EXPECT_LT((c.camera.q_B_C.toRotationMatrix() - c.imu.q_B_I.toRotationMatrix() * R_I_C).norm(), 1e-9);
  EXPECT_LT((c.camera.p_B_C - c.imu.q_B_I * p_I_C).norm(), 1e-12);
  const Eigen::Vector3d axis_B = c.camera.q_B_C * Eigen::Vector3d::UnitZ();
  EXPECT_GT(axis_B.x(), 0.9);
  EXPECT_NEAR(std::asin(-axis_B.z()) * 180 / M_PI, 19.5, 1.0);

  // The effective config stands alone (no $LOG) and reloads to the same text.
  test::TempDir dir;
  WriteConfig(c, dir / "effective.yaml");
  EXPECT_EQ(ConfigToYaml(LoadConfig(dir / "effective.yaml")), ConfigToYaml(c));
}

}  // namespace
}  // namespace vif
