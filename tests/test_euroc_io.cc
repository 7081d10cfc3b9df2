#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>

#include "support/test_support.h"
#include "vif/core/error.h"
#include "vif/io/csv.h"
#include "vif/io/euroc.h"

namespace vif {
namespace {

namespace fs = std::filesystem;

constexpr const char* kImuHeader =
    "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
    "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n";

/// Writes `rows` (after the IMU header) to root/mav0/imu0/data.csv; returns that path.
fs::path WriteImu(const test::TempDir& dir, const std::string& rows, const std::string& header = kImuHeader) {
  const fs::path file = dir.path() / "mav0" / "imu0" / "data.csv";
  fs::create_directories(file.parent_path());
  test::WriteFile(file, header + rows);
  return file;
}

/// The message of the InputError thrown by `f` (fails the test when none is thrown).
template <typename F>
std::string InputErrorOf(F f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no InputError thrown";
  return "";
}

bool Contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

std::string JoinWarnings(const std::vector<std::string>& w) {
  std::string s;
  for (const auto& x : w) s += x + "\n";
  return s;
}

// ---------- number and stamp parsing ----------

TEST(CsvParsing, StampsAreParsedExactly) {
  std::string why;
  const auto plain = io::ParseStampNs("1403715273262142976", &why);
  ASSERT_TRUE(plain);
  EXPECT_EQ(plain->t_ns, 1403715273262142976);
  EXPECT_TRUE(plain->plain_integer);
  EXPECT_EQ(plain->resolution_ns, 1);

  const auto sci = io::ParseStampNs("1.40363657975856E+018", &why);
  ASSERT_TRUE(sci);
  EXPECT_EQ(sci->t_ns, 1403636579758560000);  // exact, not through a double
  EXPECT_FALSE(sci->plain_integer);
  EXPECT_EQ(sci->resolution_ns, 10000);

  const auto decimal = io::ParseStampNs("12.000", &why);
  ASSERT_TRUE(decimal);
  EXPECT_EQ(decimal->t_ns, 12);
  EXPECT_EQ(decimal->resolution_ns, 1);

  EXPECT_FALSE(io::ParseStampNs("1403636763.853", &why));
  EXPECT_TRUE(Contains(why, "not a whole number of nanoseconds")) << why;
  EXPECT_FALSE(io::ParseStampNs("1e30", &why));
  EXPECT_TRUE(Contains(why, "out of range")) << why;
  EXPECT_FALSE(io::ParseStampNs("12abc", &why));
  EXPECT_TRUE(Contains(why, "not a number")) << why;
}

TEST(CsvParsing, NumbersRoundTripThroughShortestText) {
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<uint64_t> bits;
  for (int i = 0; i < 2000; ++i) {
    uint64_t b = bits(rng);
    double x;
    std::memcpy(&x, &b, sizeof(x));
    if (!std::isfinite(x)) continue;
    const auto back = io::ParseDouble(io::FormatDouble(x));
    ASSERT_TRUE(back);
    EXPECT_EQ(std::memcmp(&x, &*back, sizeof(x)), 0) << io::FormatDouble(x);
  }
  EXPECT_FALSE(io::ParseDouble("1.5x"));
  EXPECT_FALSE(io::ParseDouble(""));
  EXPECT_TRUE(std::isnan(*io::ParseDouble("nan")));
  EXPECT_TRUE(std::isinf(*io::ParseDouble("-inf")));
  EXPECT_EQ(*io::ParseDouble("+2.5e-3"), 2.5e-3);
}

// ---------- bad input, one kind per test ----------

TEST(EurocRead, NoMav0Folder) {
  test::TempDir dir;
  const std::string msg = InputErrorOf([&] { ReadFlightLog(dir.path()); });
  EXPECT_TRUE(Contains(msg, dir.path().string())) << msg;
  EXPECT_TRUE(Contains(msg, "no mav0/ folder")) << msg;
}

TEST(EurocRead, MissingImuFileIsAnErrorUnlessNotRequired) {
  test::TempDir dir;
  fs::create_directories(dir.path() / "mav0");
  const std::string msg = InputErrorOf([&] { ReadFlightLog(dir.path()); });
  EXPECT_TRUE(Contains(msg, "mav0/imu0/data.csv: file not found")) << msg;
  LogReadOptions options;
  options.require_imu = false;
  EXPECT_TRUE(ReadFlightLog(dir.path(), options).imu.empty());
}

TEST(EurocRead, MissingHeader) {
  test::TempDir dir;
  const fs::path f = WriteImu(dir, "", "1,0,0,0,0,0,9.8\n");
  const std::string msg = InputErrorOf([&] { ReadFlightLog(dir.path()); });
  EXPECT_TRUE(Contains(msg, f.string() + ":1: missing header")) << msg;
}

TEST(EurocRead, HeaderWithWrongColumnCount) {
  test::TempDir dir;
  const fs::path f = WriteImu(dir, "1,0,0,0,0,0,9.8\n", "#timestamp,wx,wy,wz,ax,ay\n");
  const std::string msg = InputErrorOf([&] { ReadFlightLog(dir.path()); });
  EXPECT_TRUE(Contains(msg, f.string() + ":1: header has 6 columns, expected 7")) << msg;
}

TEST(EurocRead, RowWithWrongColumnCountAmongGoodRows) {
  test::TempDir dir;
  const fs::path f = WriteImu(dir, "1000,0,0,0,0,0,9.8\n2000,0,0,0,0,9.8\n3000,0,0,0,0,0,9.8\n");
  const std::string msg = InputErrorOf([&] { ReadFlightLog(dir.path()); });
  EXPECT_TRUE(Contains(msg, f.string() + ":3: ")) << msg;
  EXPECT_TRUE(Contains(msg, "has 6 columns, expected 7")) << msg;
  EXPECT_TRUE(Contains(msg, "a valid row follows on line 4")) << msg;
}

TEST(EurocRead, UnparsableNumber) {
  test::TempDir dir;
  const fs::path f = WriteImu(dir, "1000,0,0,0,0,0,9.8\n2000,0,abc,0,0,0,9.8\n3000,0,0,0,0,0,9.8\n");
  const std::string msg = InputErrorOf([&] { ReadFlightLog(dir.path()); });
  EXPECT_TRUE(Contains(msg, f.string() + ":3: ")) << msg;
  EXPECT_TRUE(Contains(msg, "column 3 (w_y): expected a number, got 'abc'")) << msg;
}

TEST(EurocRead, NanAndInfAreRejectedEvenOnTheLastLine) {
  for (const std::string bad : {"nan", "inf", "-Infinity"}) {
    test::TempDir dir;
    const fs::path f = WriteImu(dir, "1000,0,0,0,0,0,9.8\n2000,0,0,0,0," + bad + ",9.8\n");
    const std::string msg = InputErrorOf([&] { ReadFlightLog(dir.path()); });
    EXPECT_TRUE(Contains(msg, f.string() + ":3: ")) << msg;
    EXPECT_TRUE(Contains(msg, "column 6 (a_y): value is not finite")) << msg;
  }
}

TEST(EurocRead, DuplicateTimestamp) {
  test::TempDir dir;
  const fs::path f = WriteImu(dir, "1000,0,0,0,0,0,9.8\n2000,0,0,0,0,0,9.8\n2000,0,0,0,0,0,9.8\n");
  const std::string msg = InputErrorOf([&] { ReadFlightLog(dir.path()); });
  EXPECT_TRUE(Contains(msg, f.string() + ":4: duplicate timestamp 2000 ns (same as line 3)")) << msg;
}

TEST(EurocRead, DecreasingTimestamp) {
  test::TempDir dir;
  const fs::path f = WriteImu(dir, "1000,0,0,0,0,0,9.8\n3000,0,0,0,0,0,9.8\n2000,0,0,0,0,0,9.8\n");
  const std::string msg = InputErrorOf([&] { ReadFlightLog(dir.path()); });
  EXPECT_TRUE(Contains(msg, f.string() + ":4: timestamp 2000 ns is earlier than 3000 ns on line 3")) << msg;
}

TEST(EurocRead, FractionalNanosecondStampAmongGoodRows) {
  test::TempDir dir;
  const fs::path f = WriteImu(dir, "1000,0,0,0,0,0,9.8\n2000.5,0,0,0,0,0,9.8\n3000,0,0,0,0,0,9.8\n");
  const std::string msg = InputErrorOf([&] { ReadFlightLog(dir.path()); });
  EXPECT_TRUE(Contains(msg, f.string() + ":3: ")) << msg;
  EXPECT_TRUE(Contains(msg, "not a whole number of nanoseconds")) << msg;
}

TEST(EurocRead, EmptyImuIsAnError) {
  test::TempDir dir;
  const fs::path f = WriteImu(dir, "");
  const std::string msg = InputErrorOf([&] { ReadFlightLog(dir.path()); });
  EXPECT_TRUE(Contains(msg, f.string() + ": no IMU samples")) << msg;
}

TEST(EurocRead, ImuGapIsAWarningWithLineAndLength) {
  test::TempDir dir;
  // 5 ms spacing, then a 50 ms gap before the 4th sample (line 5).
  const fs::path f =
      WriteImu(dir, "0,0,0,0,0,0,9.8\n5000000,0,0,0,0,0,9.8\n10000000,0,0,0,0,0,9.8\n60000000,0,0,0,0,0,9.8\n");
  const FlightLog log = ReadFlightLog(dir.path());
  ASSERT_EQ(log.imu.size(), 4u);
  ASSERT_EQ(log.warnings.size(), 1u) << JoinWarnings(log.warnings);
  EXPECT_EQ(log.warnings[0], f.string() + ":5: IMU gap of 0.05 s since line 4 (max_gap_s 0.02)");
  LogReadOptions wide;
  wide.max_imu_gap_s = 0.06;
  EXPECT_TRUE(ReadFlightLog(dir.path(), wide).warnings.empty());
}

TEST(EurocRead, ManyGapsAreSummarised) {
  test::TempDir dir;
  std::string rows;
  for (int i = 0; i < 30; ++i) rows += std::to_string(int64_t{i} * 100000000) + ",0,0,0,0,0,9.8\n";
  WriteImu(dir, rows);
  const FlightLog log = ReadFlightLog(dir.path());
  ASSERT_EQ(log.warnings.size(), 11u);
  EXPECT_TRUE(Contains(log.warnings.back(), "29 IMU gaps in total (only the first 10 listed)")) << log.warnings.back();
}

TEST(EurocRead, JunkTrailerIsIgnoredWithAWarningNamingItsFirstLine) {
  test::TempDir dir;
  const fs::path f = WriteImu(dir, "1000,0,0,0,0,0,9.8\n2000,0,0,0,0,0,9.8\n,,,,,,\nStep: 0.005,,,,,,\n");
  const FlightLog log = ReadFlightLog(dir.path());
  EXPECT_EQ(log.imu.size(), 2u);
  ASSERT_EQ(log.warnings.size(), 1u);
  EXPECT_TRUE(Contains(log.warnings[0], f.string() + ":4: the file ends with 2 line(s) that are not data rows"))
      << log.warnings[0];
  EXPECT_TRUE(Contains(log.warnings[0], "the 2 rows before line 4 were read")) << log.warnings[0];
}

TEST(EurocRead, ByteOrderMarkAndWindowsLineEndsAreAccepted) {
  test::TempDir dir;
  WriteImu(dir, "1000,0.5,0,0,0,0,9.8\r\n2000,0,0,0,0,0,9.75\r\n", "\xEF\xBB\xBF#t,wx,wy,wz,ax,ay,az\r\n");
  const FlightLog log = ReadFlightLog(dir.path());
  ASSERT_EQ(log.imu.size(), 2u);
  EXPECT_EQ(log.imu[0].w_I.x(), 0.5);
  EXPECT_EQ(log.imu[1].a_I.z(), 9.75);
  EXPECT_TRUE(log.warnings.empty()) << JoinWarnings(log.warnings);
}

TEST(EurocRead, GroundTruthWithNonUnitQuaternion) {
  test::TempDir dir;
  WriteImu(dir, "1000,0,0,0,0,0,9.8\n");
  const fs::path f = dir.path() / "mav0" / "state_groundtruth_estimate0" / "data.csv";
  fs::create_directories(f.parent_path());
  test::WriteFile(f,
                  "#t,px,py,pz,qw,qx,qy,qz,vx,vy,vz,bwx,bwy,bwz,bax,bay,baz\n"
                  "1000,0,0,0,1,0,0,0,0,0,0,0,0,0,0,0,0\n"
                  "2000,0,0,0,0.9,0,0,0,0,0,0,0,0,0,0,0,0\n");
  const std::string msg = InputErrorOf([&] { ReadFlightLog(dir.path()); });
  EXPECT_TRUE(Contains(msg, f.string() + ":3: quaternion (w, x, y, z) is not unit: |q| = 0.9")) << msg;
}

TEST(EurocRead, FeaturesAreGroupedByStampAndDuplicatesRejected) {
  test::TempDir dir;
  WriteImu(dir, "1000,0,0,0,0,0,9.8\n");
  const fs::path f = dir.path() / "mav0" / "features0" / "data.csv";
  fs::create_directories(f.parent_path());
  test::WriteFile(f, "#timestamp [ns],feature_id,u [px],v [px]\n100,1,10.5,20\n100,2,11,21\n200,1,12,22\n");
  const FlightLog log = ReadFlightLog(dir.path());
  ASSERT_EQ(log.features.size(), 2u);
  EXPECT_EQ(log.features[0].t_ns, 100);
  ASSERT_EQ(log.features[0].observations.size(), 2u);
  EXPECT_EQ(log.features[0].observations[1].id, 2);
  EXPECT_EQ(log.features[0].observations[0].uv, Eigen::Vector2d(10.5, 20));
  EXPECT_EQ(log.features[1].observations.size(), 1u);

  test::WriteFile(f, "#timestamp [ns],feature_id,u [px],v [px]\n100,1,10.5,20\n100,1,11,21\n");
  std::string msg = InputErrorOf([&] { ReadFlightLog(dir.path()); });
  EXPECT_TRUE(Contains(msg, f.string() + ":3: feature id 1 appears twice at timestamp 100 (also on line 2)")) << msg;
  test::WriteFile(f, "#timestamp [ns],feature_id,u [px],v [px]\n200,1,10.5,20\n100,2,11,21\n");
  msg = InputErrorOf([&] { ReadFlightLog(dir.path()); });
  EXPECT_TRUE(Contains(msg, f.string() + ":3: timestamp 100 ns is earlier than 200 ns on line 2")) << msg;
}

TEST(EurocRead, DuplicateLandmarkId) {
  test::TempDir dir;
  WriteImu(dir, "1000,0,0,0,0,0,9.8\n");
  const fs::path f = dir.path() / "mav0" / "landmarks0" / "data.csv";
  fs::create_directories(f.parent_path());
  test::WriteFile(f, "#id,x [m],y [m],z [m]\n7,1,2,3\n8,1,2,3\n7,4,5,6\n");
  const std::string msg = InputErrorOf([&] { ReadFlightLog(dir.path()); });
  EXPECT_TRUE(Contains(msg, f.string() + ":4: duplicate landmark id 7 (also on line 2)")) << msg;
}

TEST(EurocRead, MissingImageFilesAreAWarning) {
  test::TempDir dir;
  WriteImu(dir, "1000,0,0,0,0,0,9.8\n");
  const fs::path f = dir.path() / "mav0" / "cam0" / "data.csv";
  fs::create_directories(f.parent_path() / "data");
  test::WriteFile(f.parent_path() / "data" / "100.png", "x");
  test::WriteFile(f, "#timestamp [ns],filename\n100,100.png\n200,200.png\n");
  const FlightLog log = ReadFlightLog(dir.path());
  ASSERT_EQ(log.images.size(), 2u);
  EXPECT_EQ(log.images[1].file, "200.png");
  ASSERT_EQ(log.warnings.size(), 1u);
  EXPECT_TRUE(Contains(log.warnings[0], f.string() + ":3: 1 of 2 image files are missing")) << log.warnings[0];
}

TEST(EurocRead, AFileWhoseEveryRowFailsIsAnErrorNotATrailer) {
  test::TempDir dir;
  WriteImu(dir, "1000,0,0,0,0,0,9.8\n");
  const fs::path f = dir.path() / "mav0" / "features0" / "data.csv";
  fs::create_directories(f.parent_path());
  test::WriteFile(f, "#timestamp [ns],feature_id,u [px],v [px]\n100,1.32000e+02,10,20\n100,1.33000e+02,11,21\n");
  std::string msg = InputErrorOf([&] { ReadFlightLog(dir.path()); });
  EXPECT_TRUE(Contains(msg, f.string() + ":2: '100,1.32000e+02,10,20': column 2 (feature_id): expected an integer"))
      << msg;
  // Ground truth written with ';' separators: every row has one column.
  const fs::path gt = dir.path() / "mav0" / "state_groundtruth_estimate0" / "data.csv";
  fs::create_directories(gt.parent_path());
  fs::remove(f);
  test::WriteFile(gt,
                  "#t,px,py,pz,qw,qx,qy,qz,vx,vy,vz,bwx,bwy,bwz,bax,bay,baz\n"
                  "1000;0;0;0;1;0;0;0;0;0;0;0;0;0;0;0;0\n2000;0;0;0;1;0;0;0;0;0;0;0;0;0;0;0;0\n");
  msg = InputErrorOf([&] { ReadFlightLog(dir.path()); });
  EXPECT_TRUE(Contains(msg, gt.string() + ":2: ")) << msg;
  EXPECT_TRUE(Contains(msg, "has 1 columns, expected 17")) << msg;
}

TEST(EurocRead, NonPrintableBytesAreEscapedInMessages) {
  test::TempDir dir;
  const char rows[] = "1000,0,0,0,0,0,9.8\n2000,0,0\0,0,0,0,9.8\n3000,0,0,0,0,0,9.8\n";
  WriteImu(dir, std::string(rows, sizeof(rows) - 1));
  const std::string msg = InputErrorOf([&] { ReadFlightLog(dir.path()); });
  EXPECT_EQ(msg.find('\0'), std::string::npos);
  EXPECT_TRUE(Contains(msg, ":3: '2000,0,0\\x00,0,0,0,9.8': column 3 (w_y): expected a number")) << msg;
  EXPECT_TRUE(Contains(msg, "(and a valid row follows on line 4)")) << msg;
}

TEST(EurocRead, ImplausibleImuValuesAreRefusedWithLineAndLimit) {
  test::TempDir dir;
  const fs::path f = WriteImu(dir, "1000,0,0,0,0,0,9.8\n2000,0,0,0,0,0,1e300\n");
  std::string msg = InputErrorOf([&] { ReadFlightLog(dir.path()); });
  EXPECT_TRUE(Contains(msg, f.string() + ":3: specific force (a_x, a_y, a_z) [0, 0, 1e+300]")) << msg;
  EXPECT_TRUE(Contains(msg, "beyond limits.max_accel_m_s2 = 160")) << msg;
  WriteImu(dir, "1000,0,0,0,0,0,9.8\n2000,40,0,0,0,0,9.8\n");
  msg = InputErrorOf([&] { ReadFlightLog(dir.path()); });
  EXPECT_TRUE(Contains(msg, f.string() + ":3: angular rate (w_x, w_y, w_z)")) << msg;
  EXPECT_TRUE(Contains(msg, "limits.max_gyro_rad_s = 35")) << msg;
  LogReadOptions wide;
  wide.limits.max_gyro_rad_s = 50;
  EXPECT_EQ(ReadFlightLog(dir.path(), wide).imu.size(), 2u);
}

TEST(EurocRead, ForwardTimestampJumpBeyondTheLimitIsRefused) {
  test::TempDir dir;
  // +1e6 s on the last row.
  const fs::path f = WriteImu(dir, "1000,0,0,0,0,0,9.8\n2000,0,0,0,0,0,9.8\n1000000000002000,0,0,0,0,0,9.8\n");
  const std::string msg = InputErrorOf([&] { ReadFlightLog(dir.path()); });
  EXPECT_TRUE(
      Contains(msg, f.string() + ":4: timestamp jumps 1e+06 s forward from line 3 (limits.max_time_jump_s 3600)"))
      << msg;
}

TEST(EurocRead, ImplausibleGroundTruthIsRefusedWithLineAndLimit) {
  test::TempDir dir;
  WriteImu(dir, "1000,0,0,0,0,0,9.8\n");
  const fs::path f = dir.path() / "mav0" / "state_groundtruth_estimate0" / "data.csv";
  fs::create_directories(f.parent_path());
  const std::string header = "#t,px,py,pz,qw,qx,qy,qz,vx,vy,vz,bwx,bwy,bwz,bax,bay,baz\n";
  test::WriteFile(f, header + "1000,0,0,0,1,0,0,0,0,0,0,0,0,0,0,0,0\n2000,1e300,0,0,1,0,0,0,0,0,0,0,0,0,0,0,0\n");
  std::string msg = InputErrorOf([&] { ReadFlightLog(dir.path()); });
  EXPECT_TRUE(Contains(msg, f.string() + ":3: position (p_x, p_y, p_z) [1e+300, 0, 0]")) << msg;
  EXPECT_TRUE(Contains(msg, "limits.max_position_m = 10000")) << msg;
  test::WriteFile(f, header + "1000,0,0,0,1,0,0,0,0,0,0,0,0,0,0,0,0\n2000,0,0,0,1,0,0,0,0,0,-300,0,0,0,0,0,0\n");
  msg = InputErrorOf([&] { ReadFlightLog(dir.path()); });
  EXPECT_TRUE(Contains(msg, f.string() + ":3: velocity (v_x, v_y, v_z)")) << msg;
  EXPECT_TRUE(Contains(msg, "limits.max_speed_m_s = 100")) << msg;
}

TEST(EurocRead, FeaturePixelsFarOutsideTheImageAreRefused) {
  test::TempDir dir;
  WriteImu(dir, "1000,0,0,0,0,0,9.8\n");
  const fs::path f = dir.path() / "mav0" / "features0" / "data.csv";
  fs::create_directories(f.parent_path());
  test::WriteFile(f, "#timestamp [ns],feature_id,u [px],v [px]\n100,1,-50,20\n100,2,3000,21\n");
  LogReadOptions o = LogReadOptionsFor(Config{});  // 320 x 240
  const std::string msg = InputErrorOf([&] { ReadFlightLog(dir.path(), o); });
  EXPECT_TRUE(Contains(msg, f.string() + ":3: pixel (3000, 21) lies more than limits.pixel_margin_px = 100 px "
                                         "outside the 320 x 240 image"))
      << msg;
  o.limits.pixel_margin_px = 3000;
  EXPECT_EQ(ReadFlightLog(dir.path(), o).features.size(), 1u);
}

TEST(EurocRead, FeatureStampsWithoutAnImageAreAWarning) {
  test::TempDir dir;
  WriteImu(dir, "1000,0,0,0,0,0,9.8\n");
  const fs::path cam = dir.path() / "mav0" / "cam0" / "data.csv";
  fs::create_directories(cam.parent_path());
  test::WriteFile(cam, "#timestamp [ns],filename\n100,100.png\n200,200.png\n");
  const fs::path f = dir.path() / "mav0" / "features0" / "data.csv";
  fs::create_directories(f.parent_path());
  test::WriteFile(f,
                  "#timestamp [ns],feature_id,u [px],v [px]\n100,1,10,20\n150,1,11,21\n150,2,1,2\n"
                  "200,1,12,22\n250,1,13,23\n");
  const FlightLog log = ReadFlightLog(dir.path());
  ASSERT_EQ(log.warnings.size(), 1u) << JoinWarnings(log.warnings);
  EXPECT_EQ(log.warnings[0], f.string() + ":3: 2 of 4 feature stamps have no image in " + cam.string() +
                                 " (first here); their features are not used");
}

// ---------- write / read round trip ----------

double RandomDouble(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-10, 10);
  return u(rng) * std::pow(10.0, std::uniform_int_distribution<int>(-12, 3)(rng));
}

Eigen::Vector3d RandomVec(std::mt19937_64& rng) {
  return Eigen::Vector3d(RandomDouble(rng), RandomDouble(rng), RandomDouble(rng));
}

TEST(EurocWrite, RoundTripIsBitExact) {
  std::mt19937_64 rng(42);
  FlightLog log;
  int64_t t = 1403715273262142976;
  for (int i = 0; i < 500; ++i) {
    t += 4999936 + static_cast<int64_t>(rng() % 512);
    log.imu.push_back({t, RandomVec(rng), RandomVec(rng)});
  }
  for (int i = 0; i < 20; ++i) {
    const int64_t ti = log.imu[static_cast<size_t>(i) * 25].t_ns;
    log.images.push_back({ti, std::to_string(ti) + ".png"});
    FeatureFrame frame{ti, {}};
    for (int k = 0; k < 5; ++k)
      frame.observations.push_back({i * 3 + k, Eigen::Vector2d(RandomDouble(rng), RandomDouble(rng))});
    log.features.push_back(frame);
    GroundTruthState g;
    g.t_ns = ti;
    g.p_W_I = RandomVec(rng);
    g.q_W_I = Eigen::Quaterniond(Eigen::Vector4d::Random()).normalized();
    g.v_W = RandomVec(rng);
    g.b_g = RandomVec(rng);
    g.b_a = RandomVec(rng);
    log.ground_truth.push_back(g);
  }
  for (int i = 0; i < 50; ++i) log.landmarks.push_back({1000 + i, RandomVec(rng)});

  test::TempDir dir;
  WriteFlightLog(log, dir.path());
  // The random values are far beyond any plausible sensor; this test is about the bits.
  LogReadOptions unlimited;
  for (double* limit : {&unlimited.limits.max_accel_m_s2, &unlimited.limits.max_gyro_rad_s,
                        &unlimited.limits.max_position_m, &unlimited.limits.max_speed_m_s})
    *limit = std::numeric_limits<double>::max();
  const FlightLog back = ReadFlightLog(dir.path(), unlimited);
  ASSERT_EQ(back.imu.size(), log.imu.size());
  for (size_t i = 0; i < log.imu.size(); ++i) {
    EXPECT_EQ(back.imu[i].t_ns, log.imu[i].t_ns);
    EXPECT_EQ(back.imu[i].w_I, log.imu[i].w_I);
    EXPECT_EQ(back.imu[i].a_I, log.imu[i].a_I);
  }
  ASSERT_EQ(back.images.size(), log.images.size());
  for (size_t i = 0; i < log.images.size(); ++i) {
    EXPECT_EQ(back.images[i].t_ns, log.images[i].t_ns);
    EXPECT_EQ(back.images[i].file, log.images[i].file);
  }
  ASSERT_EQ(back.features.size(), log.features.size());
  for (size_t i = 0; i < log.features.size(); ++i) {
    EXPECT_EQ(back.features[i].t_ns, log.features[i].t_ns);
    ASSERT_EQ(back.features[i].observations.size(), log.features[i].observations.size());
    for (size_t k = 0; k < log.features[i].observations.size(); ++k) {
      EXPECT_EQ(back.features[i].observations[k].id, log.features[i].observations[k].id);
      EXPECT_EQ(back.features[i].observations[k].uv, log.features[i].observations[k].uv);
    }
  }
  ASSERT_EQ(back.ground_truth.size(), log.ground_truth.size());
  for (size_t i = 0; i < log.ground_truth.size(); ++i) {
    const auto &a = back.ground_truth[i], &b = log.ground_truth[i];
    EXPECT_EQ(a.t_ns, b.t_ns);
    EXPECT_EQ(a.p_W_I, b.p_W_I);
    EXPECT_EQ(a.q_W_I.coeffs(), b.q_W_I.coeffs());
    EXPECT_EQ(a.v_W, b.v_W);
    EXPECT_EQ(a.b_g, b.b_g);
    EXPECT_EQ(a.b_a, b.b_a);
  }
  ASSERT_EQ(back.landmarks.size(), log.landmarks.size());
  for (size_t i = 0; i < log.landmarks.size(); ++i) {
    EXPECT_EQ(back.landmarks[i].id, log.landmarks[i].id);
    EXPECT_EQ(back.landmarks[i].p_W, log.landmarks[i].p_W);
  }
  // No cam0/data folder: the image list is stamps only, and that is no warning.
  EXPECT_TRUE(back.warnings.empty()) << JoinWarnings(back.warnings);
  EXPECT_EQ(back.images.size(), log.images.size());

  // Rewriting with fewer streams removes the stale files, and the bytes are deterministic.
  const std::string imu_text = test::ReadFile(dir.path() / "mav0" / "imu0" / "data.csv");
  FlightLog imu_only;
  imu_only.imu = log.imu;
  WriteFlightLog(imu_only, dir.path());
  EXPECT_EQ(test::ReadFile(dir.path() / "mav0" / "imu0" / "data.csv"), imu_text);
  const FlightLog reread = ReadFlightLog(dir.path(), unlimited);
  EXPECT_TRUE(reread.images.empty());
  EXPECT_TRUE(reread.features.empty());
  EXPECT_TRUE(reread.ground_truth.empty());
  EXPECT_TRUE(reread.landmarks.empty());
  for (const auto& entry : fs::recursive_directory_iterator(dir.path())) {
    EXPECT_EQ(entry.path().string().find(".tmp"), std::string::npos) << entry.path();
  }
}

// ---------- real data ----------

TEST(RealDataEuroc, V1_01_EasyReadsCleanly) {
  VIF_REQUIRE_DATA_PATH("euroc/V1_01_easy");
  const FlightLog log = ReadFlightLog(test::DataDir() / "euroc" / "V1_01_easy");
  EXPECT_EQ(log.imu.size(), 29120u);
  EXPECT_EQ(log.images.size(), 95u);
  EXPECT_EQ(log.ground_truth.size(), 2895u);
  EXPECT_TRUE(log.warnings.empty()) << JoinWarnings(log.warnings);
  ASSERT_FALSE(log.imu.empty());
  EXPECT_EQ(log.imu[0].t_ns, 1403715273262142976);
  EXPECT_EQ(log.imu[0].w_I.x(), -0.0020943951023931952);
  EXPECT_EQ(log.imu[0].a_I.z(), -3.6938381666666662);
  EXPECT_EQ(log.images[0].file, "1403715273262142976.png");
  EXPECT_EQ(log.ground_truth[0].p_W_I.x(), 0.878895);
  EXPECT_NEAR(log.ground_truth[0].q_W_I.norm(), 1.0, 1e-15);
  EXPECT_NEAR(log.ground_truth[0].q_W_I.x(), -0.824237, 1e-6);
}

TEST(RealDataEuroc, MH_01_SpreadsheetImuIsReadWithWarnings) {
  VIF_REQUIRE_DATA_PATH("euroc/MH_01_easy/mav0/imu0/data.csv");
  const fs::path file = test::DataDir() / "euroc" / "MH_01_easy" / "mav0" / "imu0" / "data.csv";
  std::vector<std::string> warnings;
  const std::vector<ImuSample> imu = ReadImuCsv(file, 0.02, &warnings);
  EXPECT_EQ(imu.size(), 36820u);
  EXPECT_EQ(imu.front().t_ns, 1403636579758560000);
  EXPECT_EQ(imu.back().t_ns, 1403636763853560000);
  EXPECT_EQ(imu.front().a_I.x(), 8.1476917083);
  ASSERT_EQ(warnings.size(), 2u) << JoinWarnings(warnings);
  // The junk trailer starts right after the last row, on line 36822.
  EXPECT_TRUE(Contains(warnings[0], file.string() + ":36822: the file ends with 7 line(s) that are not data rows"))
      << warnings[0];
  EXPECT_TRUE(Contains(warnings[0], "the 36820 rows before line 36822 were read")) << warnings[0];
  EXPECT_TRUE(Contains(warnings[1], file.string() + ":2: timestamps written in floating-point notation (first: "
                                                    "'1.40363657975856E+018')"))
      << warnings[1];
  EXPECT_TRUE(Contains(warnings[1], "36820 of 36820 rows; they are only accurate to 10000 ns")) << warnings[1];
}

TEST(RealDataEuroc, MH_01_QuantisedStampsThatCollideAreAnError) {
  VIF_REQUIRE_DATA_PATH("euroc/MH_01_easy/mav0/imu0/data.csv");
  // The same rows with the stamps cut to 12 significant digits (10 ms at 200 Hz), as a
  // spreadsheet with a narrower column would write them: two samples now share a stamp.
  std::ifstream in(test::DataDir() / "euroc" / "MH_01_easy" / "mav0" / "imu0" / "data.csv");
  std::string line, text;
  std::getline(in, line);
  text = line + "\n";
  for (int i = 0; i < 20 && std::getline(in, line); ++i) {
    const size_t comma = line.find(',');
    const auto t = io::ParseStampNs(line.substr(0, comma), nullptr);
    ASSERT_TRUE(t);
    std::ostringstream os;
    os.precision(11);
    os << std::scientific << static_cast<double>(t->t_ns);
    text += os.str() + line.substr(comma) + "\n";
  }
  test::TempDir dir;
  const fs::path f = WriteImu(dir, "", "");
  test::WriteFile(f, text);
  const std::string msg = InputErrorOf([&] { ReadFlightLog(dir.path()); });
  EXPECT_TRUE(Contains(msg, f.string() + ":3: duplicate timestamp 1403636579760000000 ns (same as line 2)")) << msg;
  EXPECT_TRUE(Contains(msg, "written in floating-point notation")) << msg;
  EXPECT_TRUE(Contains(msg, "10000000 ns resolution")) << msg;
}

}  // namespace
}  // namespace vif
