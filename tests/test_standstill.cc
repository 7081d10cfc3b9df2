// The initial-standstill detector (pipeline/standstill.h): synthetic IMU with rotor
// vibration, and the real V1_01_easy take-off.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "support/test_support.h"
#include "vif/io/euroc.h"
#include "vif/pipeline/standstill.h"

namespace vif {
namespace {

constexpr int64_t kSecond = 1000000000;

// 200 Hz IMU: at rest with rotor vibration (a 43.7 Hz tone of 1.5 m/s² and 0.1 rad/s
// amplitude, std 1.1 m/s² and 0.07 rad/s as on V1_01's ground, plus white noise) until
// t_move, then accelerating along x at accel_after.
std::vector<ImuSample> VibratingImu(double duration_s, double t_move_s, double accel_after, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Vector3d phase(0.3 * seed, 1.1 * seed, 2.3 * seed);
  std::vector<ImuSample> imu;
  for (int64_t k = 0; k * 5000000 <= static_cast<int64_t>(duration_s * kSecond); ++k) {
    ImuSample s;
    s.t_ns = k * 5000000;
    const double t = static_cast<double>(s.t_ns) * 1e-9;
    const Eigen::Vector3d tone = (2 * M_PI * 43.7 * t + phase.array()).sin().matrix();
    const bool moving = t >= t_move_s;
    s.a_I = Eigen::Vector3d(moving ? accel_after : 0.0, 0.0, 9.81) + 1.5 * tone +
            0.2 * Eigen::Vector3d(n(rng), n(rng), n(rng));
    s.w_I = Eigen::Vector3d(0.003, -0.002, 0.001) + 0.1 * tone + 0.01 * Eigen::Vector3d(n(rng), n(rng), n(rng));
    imu.push_back(s);
  }
  return imu;
}

InitConfig Defaults() {
  InitConfig c;
  c.standstill_zero_velocity = true;
  return c;
}

TEST(Standstill, VibrationIsNotMotionAndTakeOffIsFoundWithinAWindow) {
  for (uint32_t seed = 1; seed <= 5; ++seed) {
    const auto imu = VibratingImu(8.0, 5.0, 1.0, seed);
    const int64_t end = InitialStandstillEnd(imu, 0, Defaults());
    // 1 m/s² lifts the 0.2 s mean past 0.25 m/s² within 0.2 s of the start of motion;
    // the vibration averages out of 0.2 s means (the tone to < 0.06 m/s², the white part
    // to 0.03 m/s² per axis).
    EXPECT_GE(end, 5 * kSecond - kSecond / 20) << "seed " << seed;
    EXPECT_LE(end, 5 * kSecond + kSecond / 5) << "seed " << seed;
  }
}

TEST(Standstill, ARotationIsMotionToo) {
  auto imu = VibratingImu(4.0, 100.0, 0.0, 7);
  for (auto& s : imu)
    if (s.t_ns >= 2 * kSecond) s.w_I.z() += 0.2;  // yawing at 0.2 rad/s
  const int64_t end = InitialStandstillEnd(imu, 0, Defaults());
  EXPECT_GE(end, 2 * kSecond);
  EXPECT_LE(end, 2 * kSecond + kSecond / 5);
}

TEST(Standstill, NeverMovingLastsPastTheLogAndNoImuEndsAtTheStart) {
  const auto imu = VibratingImu(3.0, 100.0, 0.0, 3);
  EXPECT_EQ(InitialStandstillEnd(imu, 0, Defaults()), imu.back().t_ns + 1);
  EXPECT_EQ(InitialStandstillEnd(imu, imu.back().t_ns + 1, Defaults()), imu.back().t_ns + 1);
  EXPECT_EQ(InitialStandstillEnd({}, 42, Defaults()), 42);
}

TEST(RealDataStandstill, V101TakeOffIsDetectedAtFiveSeconds) {
  VIF_REQUIRE_DATA_PATH("euroc/V1_01_easy");
  const FlightLog log = ReadFlightLog(test::DataDir() / "euroc/V1_01_easy");
  const int64_t t0 = log.imu.front().t_ns;
  const double end_s = static_cast<double>(InitialStandstillEnd(log.imu, t0, Defaults()) - t0) * 1e-9;
  // Ground truth: speed below 1.5 cm/s until 5.0 s, 8 cm/s at 5.25 s.
  std::cout << "V1_01_easy: at rest until " << end_s << " s\n";
  EXPECT_GT(end_s, 4.9);
  EXPECT_LT(end_s, 5.3);
}

}  // namespace
}  // namespace vif
