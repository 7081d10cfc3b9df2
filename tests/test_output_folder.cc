// The output-replacement rule (vif/io/output_folder.h) and every command that writes an
// output: run, simulate, compare, demo and evaluate --json refuse a file, a foreign
// folder, the log and a path inside it (exit 1, the target byte-identical afterwards),
// replace their own earlier output (also through a trailing / or /.), leave no staging
// folder, and take --out '' as a usage error.
#include <gtest/gtest.h>

#include <map>

#include "support/test_support.h"
#include "vif/core/config.h"
#include "vif/core/error.h"
#include "vif/io/json.h"
#include "vif/io/output_folder.h"
#include "vif/sim/simulator.h"

namespace vif {
namespace {

namespace fs = std::filesystem;
using test::RunVif;
using test::RunVifIn;

std::string SimConfig() { return (test::SourceDir() / "config" / "ardrone_sim.yaml").string(); }

bool Contains(const std::string& text, const std::string& what) { return text.find(what) != std::string::npos; }

/// Everything under `p` (itself included): relative path -> kind and content.
std::map<std::string, std::string> Snapshot(const fs::path& p) {
  std::map<std::string, std::string> out;
  const auto one = [&](const fs::path& q, const std::string& key) {
    const fs::file_status st = fs::symlink_status(q);
    if (fs::is_symlink(st))
      out[key] = "link:" + fs::read_symlink(q).string();
    else if (fs::is_directory(st))
      out[key] = "folder";
    else if (fs::is_regular_file(st))
      out[key] = "file:" + test::ReadFile(q);
    else if (fs::exists(st))
      out[key] = "other";
  };
  if (!fs::exists(fs::symlink_status(p))) return out;
  one(p, ".");
  if (fs::is_directory(fs::symlink_status(p)))
    for (const auto& e : fs::recursive_directory_iterator(p)) one(e.path(), fs::relative(e.path(), p).string());
  return out;
}

/// Fails for every entry under `dir` whose name says it is a staging or set-aside folder.
void ExpectNoStaging(const fs::path& dir) {
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    EXPECT_EQ(name.find(".tmp"), std::string::npos) << e.path();
    EXPECT_EQ(name.find(".old"), std::string::npos) << e.path();
    EXPECT_EQ(name.find(".partial"), std::string::npos) << e.path();
  }
}

class OutputRule : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir();
    Config c = LoadConfig(SimConfig());
    c.sim.duration_s = 4.0;
    sim::Simulation s = sim::Simulate(c);
    sim::WriteSimulation(s, *dir_ / "flight");
    // The same flight without its still start: every estimator refuses to initialise
    // on it without ground truth.
    const int64_t cut = s.log.imu.front().t_ns + 2'500'000'000;
    s.log.imu.erase(s.log.imu.begin(), std::find_if(s.log.imu.begin(), s.log.imu.end(),
                                                    [&](const ImuSample& x) { return x.t_ns >= cut; }));
    sim::WriteSimulation(s, *dir_ / "moving");
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static fs::path Flight() { return *dir_ / "flight"; }
  static fs::path Moving() { return *dir_ / "moving"; }

  /// Fresh targets in this test's folder: a file, a folder of notes, and a recorded log
  /// (the flight without simulator files or marker, as EuRoC publishes them).
  void SetUp() override {
    test::WriteFile(t_ / "notes.txt", "mine");
    test::WriteFile(t_ / "thesis" / "thesis.tex", "years of work");
    fs::copy(Flight(), Log(), fs::copy_options::recursive);
    fs::remove(Log() / io::kOutputMarkerName);
    fs::remove(Log() / "sim_config.yaml");
  }
  fs::path Log() const { return t_ / "log"; }
  std::string Gt() const { return (Log() / "mav0/state_groundtruth_estimate0/data.csv").string(); }

  /// `vif <args>` must exit 1 naming `named` and leave `watch` byte-identical.
  void ExpectRefused(const std::string& args, const fs::path& named, const fs::path& watch) {
    const auto before = Snapshot(watch);
    ASSERT_FALSE(before.empty()) << watch;
    const auto r = RunVif(args);
    EXPECT_EQ(r.exit_status, 1) << args << "\n" << r.output;
    EXPECT_TRUE(Contains(r.output, named.string())) << r.output;
    EXPECT_TRUE(Contains(r.output, "refusing to replace it")) << r.output;
    EXPECT_EQ(Snapshot(watch), before) << args;
    ExpectNoStaging(t_.path());
  }

  /// `vif <args>` run in an empty working folder must exit 2 and leave it empty.
  void ExpectEmptyOutIsUsage(const std::string& args) {
    test::TempDir cwd;
    const auto r = RunVifIn(cwd.path(), args);
    EXPECT_EQ(r.exit_status, 2) << args << "\n" << r.output;
    EXPECT_TRUE(Contains(r.output, "wants a path to write, got ''")) << r.output;
    EXPECT_TRUE(fs::is_empty(cwd.path())) << args;
  }

  test::TempDir t_;
  static test::TempDir* dir_;
};
test::TempDir* OutputRule::dir_ = nullptr;

// ---- vif run ----

std::string RunArgs(const fs::path& log, const std::string& out) {
  return "run --estimator ekf --config " + SimConfig() + " --log " + log.string() + " --out " + out +
         " --init-from-gt --duration 1 --quiet";
}

TEST_F(OutputRule, RunRefusesAFileAForeignFolderTheLogAndAPathInsideIt) {
  ExpectRefused(RunArgs(Log(), (t_ / "notes.txt").string()), t_ / "notes.txt", t_ / "notes.txt");
  ExpectRefused(RunArgs(Log(), (t_ / "thesis").string()), t_ / "thesis", t_ / "thesis");
  ExpectRefused(RunArgs(Log(), Log().string()), Log(), Log());
  ExpectRefused(RunArgs(Log(), (Log() / "mav0").string()), Log() / "mav0", Log());
  ExpectRefused(RunArgs(Log(), (Log() / "mav0/run").string()), Log() / "mav0/run", Log());
  ExpectRefused(RunArgs(Log(), Log().string() + "/mav0/../."), Log(), Log());
}

TEST_F(OutputRule, RunReplacesItsOwnFolderAlsoWithATrailingSlashOrDot) {
  ASSERT_EQ(RunVif(RunArgs(Log(), (t_ / "run").string())).exit_status, 0);
  EXPECT_EQ(test::ReadFile(t_ / "run" / io::kOutputMarkerName), "run\n");
  test::WriteFile(t_ / "run" / "stale.txt", "old");
  for (const std::string suffix : {"/", "/."}) {
    const auto r = RunVif(RunArgs(Log(), (t_ / "run").string() + suffix));
    EXPECT_EQ(r.exit_status, 0) << suffix << "\n" << r.output;
    EXPECT_TRUE(fs::exists(t_ / "run" / "trajectory.tum")) << suffix;
    ExpectNoStaging(t_.path());
  }
  EXPECT_FALSE(fs::exists(t_ / "run" / "stale.txt"));
  // A run folder of an earlier version (no marker) is not recognised: the user decides.
  fs::remove(t_ / "run" / io::kOutputMarkerName);
  ExpectRefused(RunArgs(Log(), (t_ / "run").string()), t_ / "run", t_ / "run");
}

TEST_F(OutputRule, RunEmptyOutIsAUsageError) { ExpectEmptyOutIsUsage(RunArgs(Log(), "''")); }

// ---- vif simulate ----

std::string SimArgs(const std::string& out, const std::string& more = "") {
  return "simulate --config " + SimConfig() + " --duration 2 --out " + out + more;
}

TEST_F(OutputRule, SimulateRefusesAFileAForeignFolderARecordedLogAndItsInputs) {
  ExpectRefused(SimArgs((t_ / "notes.txt").string()), t_ / "notes.txt", t_ / "notes.txt");
  ExpectRefused(SimArgs((t_ / "thesis").string()), t_ / "thesis", t_ / "thesis");
  ExpectRefused(SimArgs(Log().string()), Log(), Log());  // it has mav0/, but vif did not write it
  ExpectRefused(SimArgs(Log().string(), " --replay " + Gt()), Log(), Log());
  ExpectRefused(
      "simulate --config " + SimConfig() + " --from-log " + Log().string() + " --out " + (Log() / "mav0").string(),
      Log() / "mav0", Log());
}

TEST_F(OutputRule, SimulateReplacesItsOwnFolderAlsoWithATrailingSlashOrDot) {
  ASSERT_EQ(RunVif(SimArgs((t_ / "sim").string())).exit_status, 0);
  EXPECT_EQ(test::ReadFile(t_ / "sim" / io::kOutputMarkerName), "simulate\n");
  for (const std::string suffix : {"/", "/."}) {
    const auto r = RunVif(SimArgs((t_ / "sim").string() + suffix));
    EXPECT_EQ(r.exit_status, 0) << suffix << "\n" << r.output;
    EXPECT_TRUE(fs::exists(t_ / "sim" / "mav0/imu0/data.csv")) << suffix;
    ExpectNoStaging(t_.path());
  }
  // A run folder is not a simulation.
  ASSERT_EQ(RunVif(RunArgs(Log(), (t_ / "run").string())).exit_status, 0);
  ExpectRefused(SimArgs((t_ / "run").string()), t_ / "run", t_ / "run");
}

TEST_F(OutputRule, SimulateEmptyOutIsAUsageError) { ExpectEmptyOutIsUsage(SimArgs("''")); }

// ---- vif compare ----

std::string CompareArgs(const fs::path& log, const std::string& out, const std::string& init = " --init-from-gt") {
  return "compare --config " + SimConfig() + " --log " + log.string() + " --out " + out + init +
         " --align none --variants ekf_drag --duration 1 --no-plots --quiet";
}

TEST_F(OutputRule, CompareRefusesAFileAForeignFolderTheLogAndAPathInsideIt) {
  ExpectRefused(CompareArgs(Log(), (t_ / "notes.txt").string()), t_ / "notes.txt", t_ / "notes.txt");
  ExpectRefused(CompareArgs(Log(), (t_ / "thesis").string()), t_ / "thesis", t_ / "thesis");
  ExpectRefused(CompareArgs(Log(), Log().string()), Log(), Log());
  ExpectRefused(CompareArgs(Log(), (Log() / "mav0/cmp").string()), Log() / "mav0/cmp", Log());
}

TEST_F(OutputRule, CompareReplacesItsOwnFolderAndKeepsItWhenEveryVariantFails) {
  ASSERT_EQ(RunVif(CompareArgs(Log(), (t_ / "cmp").string())).exit_status, 0);
  EXPECT_EQ(test::ReadFile(t_ / "cmp" / io::kOutputMarkerName), "compare\n");
  EXPECT_EQ(test::ReadFile(t_ / "cmp" / "ekf_drag" / io::kOutputMarkerName), "run\n");
  for (const std::string suffix : {"/", "/."}) {
    const auto r = RunVif(CompareArgs(Log(), (t_ / "cmp").string() + suffix));
    EXPECT_EQ(r.exit_status, 0) << suffix << "\n" << r.output;
    ExpectNoStaging(t_.path());
  }
  // Without ground-truth initialisation every variant fails on the moving start.
  const auto before = Snapshot(t_ / "cmp");
  const auto r = RunVif(CompareArgs(Moving(), (t_ / "cmp").string(), ""));
  EXPECT_EQ(r.exit_status, 1) << r.output;
  EXPECT_TRUE(Contains(r.output, "every variant failed")) << r.output;
  EXPECT_FALSE(Contains(r.output, "report:")) << r.output;
  EXPECT_EQ(Snapshot(t_ / "cmp"), before);
  ExpectNoStaging(t_.path());
  // A fresh path stays absent.
  EXPECT_EQ(RunVif(CompareArgs(Moving(), (t_ / "cmp2").string(), "")).exit_status, 1);
  EXPECT_FALSE(fs::exists(t_ / "cmp2"));
}

TEST_F(OutputRule, CompareEmptyOutIsAUsageError) { ExpectEmptyOutIsUsage(CompareArgs(Log(), "''")); }

// ---- vif demo ----

std::string DemoArgs(const std::string& out) { return "demo --duration 3 --no-plots --quiet --out " + out; }

TEST_F(OutputRule, DemoRefusesAFileAForeignFolderAndOtherKindsAndReplacesItsOwn) {
  ExpectRefused(DemoArgs((t_ / "notes.txt").string()), t_ / "notes.txt", t_ / "notes.txt");
  ExpectRefused(DemoArgs((t_ / "thesis").string()), t_ / "thesis", t_ / "thesis");
  ExpectRefused(DemoArgs(Log().string()), Log(), Log());
  ASSERT_EQ(RunVif(CompareArgs(Log(), (t_ / "cmp").string())).exit_status, 0);
  ExpectRefused(DemoArgs((t_ / "cmp").string()), t_ / "cmp", t_ / "cmp");  // a comparison is not a demo

  auto r = RunVif(DemoArgs((t_ / "demo").string()));
  ASSERT_EQ(r.exit_status, 0) << r.output;
  EXPECT_EQ(test::ReadFile(t_ / "demo" / io::kOutputMarkerName), "demo\n");
  EXPECT_EQ(test::ReadFile(t_ / "demo" / "flight" / io::kOutputMarkerName), "simulate\n");
  r = RunVif(DemoArgs((t_ / "demo").string() + "/."));
  EXPECT_EQ(r.exit_status, 0) << r.output;
  EXPECT_TRUE(fs::exists(t_ / "demo" / "report.md"));
  EXPECT_TRUE(fs::exists(t_ / "demo" / "flight" / "mav0/imu0/data.csv"));
  ExpectNoStaging(t_.path());
}

TEST_F(OutputRule, DemoEmptyOutIsAUsageError) { ExpectEmptyOutIsUsage(DemoArgs("''")); }

// ---- vif evaluate --json ----

TEST_F(OutputRule, EvaluateJsonRefusesFilesItDidNotWriteAndItsInputs) {
  const std::string est = (t_ / "est.csv").string();
  fs::copy_file(Gt(), est);
  const auto args = [&](const std::string& json) {
    return "evaluate --gt " + Gt() + " --est " + est + " --json " + json;
  };
  ExpectRefused(args((t_ / "notes.txt").string()), t_ / "notes.txt", t_ / "notes.txt");
  ExpectRefused(args((t_ / "thesis").string()), t_ / "thesis", t_ / "thesis");
  ExpectRefused(args(Gt()), Gt(), Log());
  ExpectRefused(args(est), est, est);
  test::WriteFile(t_ / "other.json", "{\"mine\": 1}\n");
  ExpectRefused(args((t_ / "other.json").string()), t_ / "other.json", t_ / "other.json");

  auto r = RunVif(args((t_ / "m.json").string()));
  ASSERT_EQ(r.exit_status, 0) << r.output;
  EXPECT_EQ(json::ReadFile(t_ / "m.json").at(io::kJsonOutputKey).get<std::string>(), "evaluate");
  EXPECT_EQ(json::ReadFile(t_ / "m.json").at("ate_rmse_m").get<double>(), 0.0);
  r = RunVif(args((t_ / "m.json").string()));
  EXPECT_EQ(r.exit_status, 0) << r.output;
  r = RunVif(args((t_ / "m.json").string() + "/"));
  EXPECT_EQ(r.exit_status, 1) << r.output;
  EXPECT_TRUE(Contains(r.output, "names a folder, not a file")) << r.output;
  ExpectNoStaging(t_.path());
  ExpectEmptyOutIsUsage("evaluate --gt " + Gt() + " --est " + est + " --json ''");
}

TEST_F(OutputRule, CalibrateDragAndBenchJsonRefuseFilesTheyDidNotWrite) {
  const std::string calib = "calibrate-drag --log " + Log().string() + " --json ";
  ExpectRefused(calib + (t_ / "notes.txt").string(), t_ / "notes.txt", t_ / "notes.txt");
  ExpectRefused(calib + Gt(), Gt(), Log());
  ASSERT_EQ(RunVif(calib + (t_ / "drag.json").string()).exit_status, 0);
  EXPECT_EQ(json::ReadFile(t_ / "drag.json").at(io::kJsonOutputKey).get<std::string>(), "calibrate-drag");
  EXPECT_EQ(RunVif(calib + (t_ / "drag.json").string()).exit_status, 0);
  ExpectRefused("bench --quiet --json " + (t_ / "notes.txt").string(), t_ / "notes.txt", t_ / "notes.txt");
  ExpectRefused("bench --quiet --json " + (t_ / "drag.json").string(), t_ / "drag.json", t_ / "drag.json");
}

TEST_F(OutputRule, CalibrateDragWriteConfigReplacesOnlyConfigsVifWrote) {
  const fs::path rig = t_ / "rig.yaml";  // a hand-written config, also the run's input
  test::WriteFile(rig, test::ReadFile(SimConfig()));
  const std::string calib = "calibrate-drag --log " + Log().string() + " --config " + rig.string() + " --write-config ";
  ExpectRefused(calib + rig.string(), rig, rig);
  ExpectRefused(calib + (t_ / "notes.txt").string(), t_ / "notes.txt", t_ / "notes.txt");
  ASSERT_EQ(RunVif(calib + (t_ / "fitted.yaml").string()).exit_status, 0);
  EXPECT_EQ(test::ReadFile(t_ / "fitted.yaml").rfind(kConfigHeaderLine, 0), 0u);
  EXPECT_EQ(RunVif(calib + (t_ / "fitted.yaml").string()).exit_status, 0);
}

// ---- the rule itself ----

TEST(OutputFolder, AnAbandonedFolderLeavesTheTargetAndNoStaging) {
  test::TempDir t;
  {
    io::OutputFolder out(t / "x", "run", {});
    test::WriteFile(out.staging() / "a.txt", "first");
    out.Commit();
  }
  EXPECT_EQ(test::ReadFile(t / "x" / "a.txt"), "first");
  try {
    io::OutputFolder out(t / "x", "run", {});
    test::WriteFile(out.staging() / "a.txt", "second");
    throw InputError("somewhere", 0, "a failure while writing");
  } catch (const InputError&) {
  }
  EXPECT_EQ(test::ReadFile(t / "x" / "a.txt"), "first");
  ExpectNoStaging(t.path());
  EXPECT_EQ(std::distance(fs::directory_iterator(t.path()), fs::directory_iterator()), 1);
}

TEST(OutputFolder, CommitChecksTheTargetAgain) {
  test::TempDir t;
  io::OutputFolder out(t / "x", "run", {});
  test::WriteFile(t / "x", "written while the run went on");
  EXPECT_THROW(out.Commit(), InputError);
  EXPECT_EQ(test::ReadFile(t / "x"), "written while the run went on");
}

TEST(OutputFolder, RefusesOtherKindsLinksTheRootAndAnEmptyPath) {
  test::TempDir t;
  {
    io::OutputFolder out(t / "sim", "simulate", {});
    out.Commit();
  }
  try {
    io::CheckOutputFolder(t / "sim", "run", {});
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_TRUE(Contains(e.what(), "is a vif simulate output, not a run one")) << e.what();
  }
  fs::create_directory_symlink(t / "sim", t / "link");
  EXPECT_THROW(io::CheckOutputFolder(t / "link", "simulate", {}), InputError);
  EXPECT_THROW(io::CheckOutputFolder("/", "run", {}), InputError);
  EXPECT_THROW(io::CheckOutputFolder("", "run", {}), InputError);
  fs::create_directory(t / "empty");
  EXPECT_NO_THROW(io::CheckOutputFolder(t / "empty", "run", {}));
  EXPECT_NO_THROW(io::CheckOutputFolder(t / "absent", "run", {}));
}

TEST(OutputFolder, InputsAreComparedResolved) {
  test::TempDir t;
  fs::create_directories(t / "logs" / "a" / "mav0");
  fs::create_directory_symlink(t / "logs", t / "alias");
  // The input named through a link, the output through the real path, and back.
  EXPECT_THROW(io::CheckOutputFolder(t / "logs" / "a", "run", {t / "alias" / "a"}), InputError);
  EXPECT_THROW(io::CheckOutputFolder(t / "alias" / "a" / "mav0" / ".", "run", {t / "logs" / "a"}), InputError);
  EXPECT_THROW(io::CheckOutputFolder(t / "logs", "run", {t / "alias" / "a" / "mav0"}), InputError);
  EXPECT_THROW(io::CheckOutputFolder(t / "logs" / "a" / "new" / "", "run", {t / "logs" / "a"}), InputError);
  EXPECT_NO_THROW(io::CheckOutputFolder(t / "logs" / "ab", "run", {t / "logs" / "a"}));
  EXPECT_NO_THROW(io::CheckOutputFolder(t / "run", "run", {t / "logs" / "a", fs::path()}));
}

TEST(OutputFolder, JsonOutputsCarryTheirKindAndReplaceOnlyTheirOwn) {
  test::TempDir t;
  json::Value v = json::Value::object();
  v["x"] = 1;
  io::WriteJsonOutput(v, t / "a.json", "evaluate", {});
  const json::Value back = json::ReadFile(t / "a.json");
  EXPECT_EQ(std::prev(back.end()).key(), io::kJsonOutputKey);
  EXPECT_EQ(back.at("x").get<int64_t>(), 1);
  v["x"] = 2;
  io::WriteJsonOutput(v, t / "a.json", "evaluate", {});
  EXPECT_EQ(json::ReadFile(t / "a.json").at("x").get<int64_t>(), 2);
  EXPECT_THROW(io::WriteJsonOutput(v, t / "a.json", "bench", {}), InputError);
  test::WriteFile(t / "b.json", "not json");
  EXPECT_THROW(io::WriteJsonOutput(v, t / "b.json", "evaluate", {}), InputError);
  EXPECT_EQ(test::ReadFile(t / "b.json"), "not json");
  EXPECT_THROW(io::WriteJsonOutput(v, t / "c.json", "evaluate", {t / "c.json"}), InputError);
  EXPECT_FALSE(fs::exists(t / "c.json"));
  ExpectNoStaging(t.path());
}

}  // namespace
}  // namespace vif
