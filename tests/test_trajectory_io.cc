// Trajectory reading/writing (TUM, ASL CSV) and the JSON files (nlohmann-json under vif rules).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>

#include "support/test_support.h"
#include "vif/core/error.h"
#include "vif/io/json.h"
#include "vif/io/trajectory_io.h"

namespace vif {
namespace {

/// Runs ParseTrajectory and returns the InputError message ("" if none was thrown).
std::string ParseError(const std::string& text, const std::string& name = "traj.txt") {
  try {
    ParseTrajectory(text, name);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(TrajectoryIo, ReadsTumWithCommentsBlankLinesAndTabs) {
  const std::string text =
      "# ground truth\n"
      "\n"
      "1.5 1 2 3 0 0 0 1\n"
      "  2.25\t-1e-3 +2 3.5   0 0 0.70710678118654752 0.70710678118654752\r\n"
      "# trailing comment\n";
  TrajectoryFormat format = TrajectoryFormat::kAslState;
  const Trajectory t = ParseTrajectory(text, "x.txt", &format);
  EXPECT_EQ(format, TrajectoryFormat::kTum);
  ASSERT_EQ(t.poses.size(), 2u);
  EXPECT_TRUE(t.covariances.empty());
  EXPECT_EQ(t.poses[0].t_s, 1.5);
  EXPECT_EQ(t.poses[0].p, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(t.poses[1].t_s, 2.25);
  EXPECT_EQ(t.poses[1].p, Eigen::Vector3d(-1e-3, 2, 3.5));
  // TUM order is qx qy qz qw: a 90 degree yaw.
  EXPECT_NEAR(t.poses[1].q.z(), std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(t.poses[1].q.w(), std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(t.poses[1].q.x(), 0.0, 0.0);
}

TEST(TrajectoryIo, NormalisesNearlyUnitQuaternionAndRejectsOthers) {
  const Trajectory t = ParseTrajectory("0 0 0 0 0 0 0 1.0009\n", "q.txt");
  EXPECT_NEAR(t.poses[0].q.norm(), 1.0, 1e-15);
  EXPECT_NEAR(t.poses[0].q.w(), 1.0, 1e-15);
  const std::string e = ParseError("0 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1.0011\n", "q.txt");
  EXPECT_NE(e.find("q.txt:2"), std::string::npos) << e;
  EXPECT_NE(e.find("quaternion norm 1.0011"), std::string::npos) << e;
  EXPECT_NE(ParseError("0 0 0 0 0 0 0 0\n").find("quaternion norm 0"), std::string::npos);
}

TEST(TrajectoryIo, TumErrorsNameFileLineAndProblem) {
  const std::string head = "# c\n0 0 0 0 0 0 0 1\n";
  std::string e = ParseError(head + "1 0 0 0 0 0 1\n");
  EXPECT_NE(e.find("traj.txt:3: expected 8 whitespace-separated columns"), std::string::npos) << e;
  EXPECT_NE(e.find("found 7"), std::string::npos) << e;
  e = ParseError(head + "1 0 abc 0 0 0 0 1\n");
  EXPECT_NE(e.find("traj.txt:3: column 3 (ty) is not a number: 'abc'"), std::string::npos) << e;
  e = ParseError(head + "1 0 0 nan 0 0 0 1\n");
  EXPECT_NE(e.find("traj.txt:3: column 4 (tz) is not finite: 'nan'"), std::string::npos) << e;
  e = ParseError(head + "1 inf 0 0 0 0 0 1\n");
  EXPECT_NE(e.find("column 2 (tx) is not finite"), std::string::npos) << e;
  e = ParseError(head + "-1 0 0 0 0 0 0 1\n");
  EXPECT_NE(e.find("traj.txt:3: timestamp -1 is before the previous one (0 on line 2)"), std::string::npos) << e;
  e = ParseError("# only comments\n\n");
  EXPECT_NE(e.find("traj.txt: no poses found"), std::string::npos) << e;
  e = ParseError("1,2\n");
  EXPECT_NE(e.find("traj.txt:1: expected 8 (timestamp[ns]"), std::string::npos) << e;
}

TEST(TrajectoryIo, RepeatedStampKeepsTheFirstPoseWithAWarning) {
  std::vector<std::string> warnings;
  const Trajectory t = ParseTrajectory("0 0 0 0 0 0 0 1\n1.5 1 0 0 0 0 0 1\n1.5000 2 0 0 0 0 0 1\n2 3 0 0 0 0 0 1\n",
                                       "d.txt", nullptr, &warnings);
  ASSERT_EQ(t.poses.size(), 3u);
  EXPECT_EQ(t.poses[1].p.x(), 1.0);
  EXPECT_EQ(t.poses[2].p.x(), 3.0);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_EQ(warnings[0],
            "d.txt:3: timestamp 1.5000 repeats line 2; this pose is ignored, the "
            "first one is kept");
  // Without a warnings sink the line is still dropped.
  EXPECT_EQ(ParseTrajectory("0 0 0 0 0 0 0 1\n0 0 0 0 0 0 0 1\n", "d.txt").poses.size(), 1u);
}

TEST(TrajectoryIo, ReadsAslPoseAndStateWithDifferentHeaders) {
  // The official EuRoC header.
  const std::string official =
      "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], "
      "q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], "
      "b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], "
      "b_a_RS_S_z [m s^-2]\n"
      "1403715273262142976,0.878895,2.1834,0.948427,1,0,0,0,0,0,0,0,0,0,0,0,0\n"
      "1403715273312143104, 0.9, 2.2, 0.95, 0, 1, 0, 0, 0,0,0,0,0,0,0,0,0\r\n";
  TrajectoryFormat format = TrajectoryFormat::kTum;
  Trajectory t = ParseTrajectory(official, "gt.csv", &format);
  EXPECT_EQ(format, TrajectoryFormat::kAslState);
  ASSERT_EQ(t.poses.size(), 2u);
  EXPECT_DOUBLE_EQ(t.poses[0].t_s, 1403715273.262142976);
  EXPECT_EQ(t.poses[1].p, Eigen::Vector3d(0.9, 2.2, 0.95));
  EXPECT_EQ(t.poses[1].q.x(), 1.0);  // ASL order is w x y z
  EXPECT_EQ(t.poses[1].q.w(), 0.0);

  // The recomputed V1_01 header, and one without '#'.
  for (const std::string header : {"#time(ns),px,py,pz,qw,qx,qy,qz\n", "timestamp,px,py,pz,qw,qx,qy,qz\n"}) {
    t = ParseTrajectory(header + "100,1,2,3,1,0,0,0\n200,1,2,3,0,0,0,1\n", "p.csv", &format);
    EXPECT_EQ(format, TrajectoryFormat::kAslPose);
    ASSERT_EQ(t.poses.size(), 2u);
    EXPECT_DOUBLE_EQ(t.poses[1].t_s, 200e-9);
    EXPECT_EQ(t.poses[1].q.z(), 1.0);
  }
}

TEST(TrajectoryIo, AslErrorsNameFileLineAndProblem) {
  const std::string head = "#t,px,py,pz,qw,qx,qy,qz\n100,0,0,0,1,0,0,0\n";
  std::string e = ParseError(head + "200,0,0,0,1,0,0,0,5\n", "a.csv");
  EXPECT_NE(e.find("a.csv:3: expected 8 comma-separated columns like the lines before, found 9"), std::string::npos)
      << e;
  e = ParseError(head + "1.40363657975856E+018,0,0,0,1,0,0,0\n", "a.csv");
  EXPECT_NE(e.find("a.csv:3: column 1 (timestamp) is not an integer number of nanoseconds"), std::string::npos) << e;
  e = ParseError(head + "200,0,0,x,1,0,0,0\n", "a.csv");
  EXPECT_NE(e.find("a.csv:3: column 4 (pz) is not a number: 'x'"), std::string::npos) << e;
  e = ParseError(head + "200,0,0,0,1,0,0,\n", "a.csv");
  EXPECT_NE(e.find("a.csv:3: column 8 (qz) is not a number: ''"), std::string::npos) << e;
  e = ParseError(head + "99,0,0,0,1,0,0,0\n", "a.csv");
  EXPECT_NE(e.find("a.csv:3: timestamp 99 is before the previous one (100 on line 2)"), std::string::npos) << e;
  e = ParseError(head + "200,0,0,0,0.5,0,0,0\n", "a.csv");
  EXPECT_NE(e.find("a.csv:3: quaternion norm 0.5"), std::string::npos) << e;
  // The extra state columns must be numbers too.
  e = ParseError("1,0,0,0,1,0,0,0,0,0,0,0,0,0,0,0,oops\n", "s.csv");
  EXPECT_NE(e.find("s.csv:1: column 17 (baz) is not a number: 'oops'"), std::string::npos) << e;
}

TEST(TrajectoryIo, MissingFileAndFolderAreInputErrors) {
  test::TempDir dir;
  EXPECT_THROW(ReadTrajectory(dir / "absent.txt"), InputError);
  try {
    ReadTrajectory(dir.path());
    FAIL() << "no error for a folder";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("is a folder"), std::string::npos) << e.what();
  }
}

TEST(TrajectoryIo, DevicesAreRefusedNotReadWithoutEnd) {
  // /dev/null first: a reader that does not refuse it fails here, before /dev/zero.
  for (const char* device : {"/dev/null", "/dev/zero"}) {
    try {
      ReadTrajectory(device);
      FAIL() << "no error for " << device;
    } catch (const InputError& e) {
      ASSERT_EQ(std::string(e.what()), std::string(device) + ": not a regular file");
    }
    try {
      json::ReadFile(device);
      FAIL() << "no error for " << device;
    } catch (const InputError& e) {
      ASSERT_EQ(std::string(e.what()), std::string(device) + ": not a regular file");
    }
  }
}

TEST(TrajectoryIo, NulBytesAreEscapedInMessages) {
  const std::string msg = ParseError(std::string("1 2 3 4 0 0 0 1\n2 x\0y 3 4 0 0 0 1\n", 34));
  EXPECT_EQ(msg.find('\0'), std::string::npos);
  EXPECT_NE(msg.find("traj.txt:2: column 2 (tx) is not a number: 'x\\x00y'"), std::string::npos) << msg;
}

TEST(TrajectoryIo, TumWriteReadRoundTripIsExact) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-10, 10);
  Trajectory t;
  double time = 1403715273.262142976;
  for (int i = 0; i < 200; ++i) {
    TrajectoryPose p;
    time += 0.005 + 1e-3 * std::abs(u(rng));
    p.t_s = time;
    p.p = Eigen::Vector3d(u(rng), u(rng), u(rng)) * 1e-3;
    p.q = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized();
    t.poses.push_back(p);
  }
  test::TempDir dir;
  const auto path = dir / "traj.tum";
  WriteTrajectoryTum(t, path);
  EXPECT_FALSE(std::filesystem::exists(dir / "traj.tum.tmp"));
  TrajectoryFormat format = TrajectoryFormat::kAslPose;
  const Trajectory back = ReadTrajectory(path, &format);
  EXPECT_EQ(format, TrajectoryFormat::kTum);
  ASSERT_EQ(back.poses.size(), t.poses.size());
  for (size_t i = 0; i < t.poses.size(); ++i) {
    EXPECT_EQ(back.poses[i].t_s, t.poses[i].t_s) << i;
    EXPECT_EQ(back.poses[i].p, t.poses[i].p) << i;
    EXPECT_LT((back.poses[i].q.coeffs() - t.poses[i].q.coeffs()).norm(), 1e-15) << i;
  }
  // Same input, same bytes.
  const auto path2 = dir / "again.tum";
  WriteTrajectoryTum(back, path2);
  EXPECT_EQ(test::ReadFile(path), test::ReadFile(path2));
}

TEST(TrajectoryIo, WriteNeverLeavesHalfAFile) {
  test::TempDir dir;
  const auto path = dir / "good.tum";
  test::WriteFile(path, "keep me\n");
  Trajectory bad;
  bad.poses.resize(2);
  bad.poses[1].t_s = 1;
  bad.poses[1].p.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(WriteTrajectoryTum(bad, path), InputError);
  bad.poses[1].p.x() = 0;
  bad.poses[1].t_s = 0;
  EXPECT_THROW(WriteTrajectoryTum(bad, path), InputError);
  EXPECT_EQ(test::ReadFile(path), "keep me\n");
  Trajectory ok;
  ok.poses.resize(1);
  EXPECT_THROW(WriteTrajectoryTum(ok, dir / "no_such_folder" / "x.tum"), InputError);
  EXPECT_EQ(FormatTrajectoryTum(ok), "# timestamp tx ty tz qx qy qz qw\n0 0 0 0 0 0 0 1\n");
}

TEST(RealDataTrajectoryIo, ReadsEveryShippedTrajectory) {
  VIF_REQUIRE_DATA_PATH("eval/tum_fr2_desk");
  VIF_REQUIRE_DATA_PATH("euroc/ground_truth");
  VIF_REQUIRE_DATA_PATH("euroc/V1_01_easy");
  const auto d = test::DataDir();
  struct Case {
    std::string file;
    TrajectoryFormat format;
    size_t poses;
  };
  const Case cases[] = {
      {"eval/tum_fr2_desk/groundtruth.txt", TrajectoryFormat::kTum, 20957},
      {"eval/tum_fr2_desk/estimate_orb.txt", TrajectoryFormat::kTum, 2893},
      {"euroc/V1_01_easy/mav0/state_groundtruth_estimate0/data.csv", TrajectoryFormat::kAslState, 2895},
      {"euroc/V1_01_easy/groundtruth_original_200hz.tum", TrajectoryFormat::kTum, 28712},
      {"euroc/ground_truth/V2_01_easy.csv", TrajectoryFormat::kAslState, 22401},
  };
  for (const auto& c : cases) {
    TrajectoryFormat format = TrajectoryFormat::kTum;
    std::vector<std::string> warnings;
    const Trajectory t = ReadTrajectory(d / c.file, &format, &warnings);
    EXPECT_EQ(format, c.format) << c.file;
    EXPECT_EQ(t.poses.size() + warnings.size(), c.poses) << c.file;
    // Only the TUM desk ground truth repeats a stamp (line 10863).
    EXPECT_EQ(warnings.size(), c.file == cases[0].file ? 1u : 0u) << c.file;
    for (size_t i = 1; i < t.poses.size(); ++i) ASSERT_GT(t.poses[i].t_s, t.poses[i - 1].t_s);
  }
  std::vector<std::string> warnings;
  ReadTrajectory(d / cases[0].file, nullptr, &warnings);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("groundtruth.txt:10863: timestamp 1311868229.5760 repeats line 10862"), std::string::npos)
      << warnings[0];
  const Trajectory v1 = ReadTrajectory(d / cases[2].file);
  EXPECT_DOUBLE_EQ(v1.poses[0].t_s, 1403715273.262142976);
  EXPECT_DOUBLE_EQ(v1.poses[0].p.y(), 2.1834);
  EXPECT_DOUBLE_EQ(v1.poses[0].q.w(), 0.069433 / Eigen::Vector4d(0.069433, -0.824237, -0.106942, -0.551702).norm());
}

// ---------------------------------------------------------------------------
// JSON

TEST(Json, DumpKeepsInsertionOrderAndWritesNullForNonFinite) {
  json::Value o = json::Value::object();
  o["b"] = 1;
  o["a"] = "q\"uote\\ \n\t\x01 é";
  o["nan"] = std::numeric_limits<double>::quiet_NaN();
  o["inf"] = -std::numeric_limits<double>::infinity();
  o["x"] = 0.1;
  o["b"] = 2;  // replaced in place, order kept
  o["empty"] = json::Value::object();
  EXPECT_EQ(json::Dump(o),
            "{\n  \"b\": 2,\n  \"a\": \"q\\\"uote\\\\ \\n\\t\\u0001 é\",\n  \"nan\": null,\n"
            "  \"inf\": null,\n  \"x\": 0.1,\n  \"empty\": {}\n}\n");
  EXPECT_TRUE(json::Number(std::numeric_limits<double>::quiet_NaN()).is_null());
  EXPECT_EQ(json::Number(2.5), json::Value(2.5));
}

TEST(Json, InvalidUtf8BecomesReplacementCharacter) {
  EXPECT_EQ(json::Dump(json::Value(std::string("a\xff"
                                               "b\xc3"))),
            "\"a\xEF\xBF\xBD"
            "b\xEF\xBF\xBD\"\n");
}

TEST(Json, NumbersRoundTripExactly) {
  const double values[] = {
      0.1,           1.0 / 3.0, 1e-300, 1.7976931348623157e308, -2.5, 0.0, 4.9406564584124654e-324, 1311868164.363181,
      123456789012.0};
  for (double v : values) {
    const std::string s = json::Dump(json::Value(v));
    EXPECT_EQ(json::Parse(s).get<double>(), v) << s;
  }
  EXPECT_EQ(json::Dump(json::Value(int64_t{-9007199254740993})), "-9007199254740993\n");
  EXPECT_EQ(json::Dump(json::Value(uint64_t{18446744073709551615u})), "18446744073709551615\n");
}

TEST(Json, ParseErrorsNameSourceAndLine) {
  const auto err = [](const std::string& text) -> std::string {
    try {
      json::Parse(text, "m.json");
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(
      err("{\n \"a\": 1,\n \"b\" 2\n}").find("m.json:3: invalid JSON: syntax error while parsing object separator"),
      std::string::npos)
      << err("{\n \"a\": 1,\n \"b\" 2\n}");
  EXPECT_NE(err("[1,\n 2").find("m.json:2: invalid JSON: syntax error"), std::string::npos);
  EXPECT_NE(err("[01]").find("m.json:1: invalid JSON"), std::string::npos);
  EXPECT_NE(err("[NaN]").find("invalid literal"), std::string::npos);
  EXPECT_NE(err("\"\\ud800\"").find("surrogate"), std::string::npos);
  EXPECT_NE(err("{} x").find("expected end of input"), std::string::npos);
  EXPECT_NE(err("").find("unexpected end of input"), std::string::npos);
  EXPECT_NE(err("[1e400]").find("m.json: invalid JSON: number overflow"), std::string::npos) << err("[1e400]");
  // Deep nesting is parsed without recursion: an error, not a stack overflow.
  EXPECT_NE(err(std::string(100000, '[')).find("unexpected end of input"), std::string::npos);
}

TEST(Json, WriteFileIsAtomic) {
  test::TempDir dir;
  json::Value v = json::Value::object();
  v["k"] = 1;
  json::WriteFile(v, dir / "m.json");
  EXPECT_EQ(test::ReadFile(dir / "m.json"), "{\n  \"k\": 1\n}\n");
  EXPECT_EQ(json::ReadFile(dir / "m.json"), v);
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.path()), std::filesystem::directory_iterator()), 1);
  EXPECT_THROW(json::WriteFile(v, dir / "missing" / "m.json"), InputError);
  EXPECT_THROW(json::ReadFile(dir / "absent.json"), InputError);
}

}  // namespace
}  // namespace vif
