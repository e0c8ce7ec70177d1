// Runs the dlvins binary like a user: help texts, JSON output, plots, and bad input.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <chrono>
#include <fstream>
#include <thread>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "support/cli_run.h"
#include "support/test_paths.h"

namespace {

using ::testing::HasSubstr;
namespace t = dlvins::testing;
namespace fs = std::filesystem;

using t::CliRun;
CliRun dlvins(const std::string& args) { return t::runDlvins(args); }

std::string peers() { return (t::sharedDir() / "data/peer_trajectories").string(); }

TEST(Cli, HelpExplainsEveryCommand) {
  const CliRun top = dlvins("--help");
  EXPECT_EQ(top.rc, 0);
  for (const char* cmd : {"run", "eval", "plot", "simulate", "demo", "models", "extract", "match", "bench"}) EXPECT_THAT(top.out, HasSubstr(cmd));
  const CliRun run = dlvins("run --help");
  EXPECT_EQ(run.rc, 0);
  for (const char* opt : {"--dataset", "--frontend", "--mode", "--config", "--set", "--sequential", "--models-dir",
                          "--quiet", "mono", "xfeat_lk", "aliked_lk", "ROS 2 bag", "faults.*", "5 stopped by a fault"})
    EXPECT_THAT(run.out, HasSubstr(opt));
  EXPECT_THAT(run.out, ::testing::Not(HasSubstr("not available")));
  const CliRun simulate = dlvins("simulate --help");
  EXPECT_EQ(simulate.rc, 0);
  for (const char* opt : {"--out", "--preset", "--profile", "--time-offset", "--imu-pose"})
    EXPECT_THAT(simulate.out, HasSubstr(opt));
  const CliRun ate = dlvins("eval ate --help");
  EXPECT_EQ(ate.rc, 0);
  for (const char* opt : {"--gt", "--est", "--align", "--max-diff", "--offset", "--n-align", "--json", "--format"})
    EXPECT_THAT(ate.out, HasSubstr(opt));
  const CliRun rpe = dlvins("eval rpe --help");
  EXPECT_EQ(rpe.rc, 0);
  for (const char* opt : {"--delta", "--delta-unit", "--all-pairs"}) EXPECT_THAT(rpe.out, HasSubstr(opt));
  const CliRun plot = dlvins("plot --help");
  EXPECT_EQ(plot.rc, 0);
  EXPECT_THAT(plot.out, HasSubstr("--label"));
  EXPECT_EQ(dlvins("demo --help").rc, 0);
  EXPECT_NE(dlvins("").rc, 0) << "a subcommand is required";
  EXPECT_NE(dlvins("eval ate --gt x").rc, 0) << "--est is required";
}

TEST(Cli, EvalAteReproducesEvoAndWritesJson) {
  DLVINS_REQUIRE_SHARED();
  const auto dir = t::makeTempDir("cli");
  const std::string vins = peers() + "/vinsmono_MH_01_kavehsgh";
  const CliRun r = dlvins("eval ate --gt " + vins + "/ground_truth_leica_position.tum --est " + vins +
                       "/vins_tum.txt --max-diff 0.1 --json " + (dir / "ate.json").string());
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("rmse 0.140305 m"));
  EXPECT_THAT(r.out, HasSubstr("pairs 771"));
  std::ifstream in(dir / "ate.json");
  const auto j = nlohmann::json::parse(in);
  for (const char* key : {"pairs", "rmse", "mean", "median", "std", "min", "max", "scale", "gt_length_m", "failed"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["pairs"], 771);
  EXPECT_NEAR(j["rmse"].get<double>(), 0.1403045640930528, 1e-9);
  EXPECT_FALSE(j["failed"].get<bool>());
}

TEST(Cli, EvalRpeAndSim3) {
  DLVINS_REQUIRE_SHARED();
  const std::string kitti = peers() + "/evo_testdata";
  const CliRun rpe = dlvins("eval rpe --gt " + kitti + "/KITTI_00_gt.txt --est " + kitti +
                         "/KITTI_00_ORB.txt --delta 10 --delta-unit m");
  ASSERT_EQ(rpe.rc, 0) << rpe.out;
  EXPECT_THAT(rpe.out, HasSubstr("trans rmse 0.226261 m"));
  const CliRun sim3 = dlvins("eval ate --align sim3 --gt " + kitti + "/KITTI_00_gt.txt --est " + kitti + "/KITTI_00_ORB.txt");
  ASSERT_EQ(sim3.rc, 0) << sim3.out;
  EXPECT_THAT(sim3.out, HasSubstr("rmse 0.937709 m"));
}

TEST(Cli, PlotWritesAPng) {
  DLVINS_REQUIRE_SHARED();
  const auto dir = t::makeTempDir("cli");
  const std::string gt = (t::sharedDir() / "data/euroc_gt_tum/MH_01_easy.txt").string();
  const std::string rpg = peers() + "/rpg_euroc_vio";
  const auto png = dir / "cmp.png";
  const CliRun r = dlvins("plot --gt " + gt + " --est " + rpg + "/vio_mono_MH_01.txt --est " + rpg +
                       "/vio_stereo_MH_01.txt --label mono --label stereo --align posyaw --out " + png.string());
  ASSERT_EQ(r.rc, 0) << r.out;
  std::ifstream in(png, std::ios::binary);
  char sig[8] = {};
  in.read(sig, 8);
  EXPECT_EQ(std::string(sig + 1, 3), "PNG");
  EXPECT_GT(fs::file_size(png), 20000u);
  EXPECT_NE(dlvins("plot --gt " + gt + " --est " + rpg + "/vio_mono_MH_01.txt --label a --label b --out x.png").rc, 0);
}

TEST(Cli, DemoRunsEndToEnd) {
  const auto dir = t::makeTempDir("cli");
  const CliRun r = dlvins("demo --no-plot --duration 3 --out " + dir.string());
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("ATE (se3"));
  EXPECT_TRUE(fs::exists(dir / "ate.json"));
  // The demo's outputs are ordinary inputs for eval.
  const CliRun ate = dlvins("eval ate --gt " + (dir / "sequence/mav0/state_groundtruth_estimate0/data.csv").string() +
                            " --est " + (dir / "run/odometry.tum").string());
  EXPECT_EQ(ate.rc, 0) << ate.out;
}

/// Expects a non-zero exit and one error line naming `location` (file:line: field 'x').
void expectError(const std::string& args, const std::string& location, const std::string& message) {
  const CliRun r = dlvins(args);
  EXPECT_NE(r.rc, 0) << args;
  EXPECT_THAT(r.out, HasSubstr("error: " + location)) << r.out;
  EXPECT_THAT(r.out, HasSubstr(message)) << r.out;
  EXPECT_THAT(r.out, ::testing::Not(HasSubstr("terminate called"))) << r.out;
}

TEST(CliBadInput, EachCaseNamesFileLineAndField) {
  const auto dir = t::makeTempDir("cli");
  const auto good = t::writeFile(dir / "good.tum", "1.0 0 0 0 0 0 0 1\n2.0 1 0 0 0 0 0 1\n3.0 2 0 0 0 0 0 1\n");
  const std::string g = good.string();
  expectError("eval ate --gt " + (dir / "missing.tum").string() + " --est " + g, (dir / "missing.tum").string(),
              "file not found");
  const auto malformed = t::writeFile(dir / "bad.tum", "1.0 0 0 0 0 0 0 1\n2.0 0 0 zz 0 0 0 1\n");
  expectError("eval ate --gt " + g + " --est " + malformed.string(), malformed.string() + ":2: field 'tz'",
              "not a number");
  expectError("eval ate --format bag --gt " + g + " --est " + g, "field '--format'", "unknown trajectory format");
  const auto odd = t::writeFile(dir / "odd.txt", "1 2 3 4 5\n");
  expectError("eval ate --gt " + g + " --est " + odd.string(), odd.string() + ":1:", "cannot detect");
  const auto back = t::writeFile(dir / "back.tum", "1.0 0 0 0 0 0 0 1\n3.0 0 0 0 0 0 0 1\n2.0 0 0 0 0 0 0 1\n");
  expectError("eval ate --gt " + g + " --est " + back.string(), back.string() + ":3: field 'timestamp'",
              "non-monotonic");
  const auto dup = t::writeFile(dir / "dup.tum", "1.0 0 0 0 0 0 0 1\n1.0 0 0 0 0 0 0 1\n");
  expectError("eval ate --gt " + g + " --est " + dup.string(), dup.string() + ":2: field 'timestamp'", "duplicate");
  const auto nan = t::writeFile(dir / "nan.tum", "1.0 0 0 0 0 0 0 1\n2.0 0 0 0 nan 0 0 1\n");
  expectError("eval ate --gt " + g + " --est " + nan.string(), nan.string() + ":2: field 'qx'", "not finite");
  const auto later = t::writeFile(dir / "later.tum", "100.0 0 0 0 0 0 0 1\n101.0 1 0 0 0 0 0 1\n");
  expectError("eval ate --gt " + g + " --est " + later.string(), later.string() + ": field 'timestamp'",
              "do not overlap");
  expectError("eval ate --align se2 --gt " + g + " --est " + g, "field '--align'", "unknown alignment");
  expectError("eval rpe --delta-unit parsec --gt " + g + " --est " + g, "field '--delta-unit'", "unknown delta unit");
  expectError("run --set tracker.max_feature=150 --list-options", "--set: field 'tracker.max_feature'",
              "did you mean tracker.max_features");
  expectError("run --out " + (dir / "o").string() + " --dataset " + (dir / "nowhere").string(),
              (dir / "nowhere").string(), "dataset not found");
  // Rejected before anything is simulated or written.
  expectError("simulate --out " + (dir / "sim").string() + " --imu-pose 0.1,0,0", "field '--imu-pose'",
              "expected 6 comma-separated numbers");
  expectError("simulate --out " + (dir / "sim").string() + " --imu-pose 0.1,0,0,x,0,0", "field '--imu-pose'",
              "'x' is not a number");
  EXPECT_FALSE(fs::exists(dir / "sim"));
}

/// Starts `dlvins run ... --out out` in the background; returns its pid (its output into out.log).
pid_t startRun(const fs::path& out, const std::string& duration) {
  const pid_t pid = fork();
  if (pid == 0) {
    const char* env = std::getenv("DLVINS_BINARY");
    const std::string bin = env ? env : DLVINS_BINARY_PATH;
    const std::string log = out.string() + ".log", data = (t::sharedDir() / "data/euroc_MH_01_easy_clip").string();
    freopen(log.c_str(), "w", stdout);
    freopen(log.c_str(), "a", stderr);
    execl(bin.c_str(), bin.c_str(), "run", "--dataset", data.c_str(), "--out", out.c_str(), "--duration",
          duration.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  return pid;
}

std::size_t poseLines(const fs::path& file) {
  std::ifstream in(file);
  std::size_t n = 0;
  for (std::string line; std::getline(in, line);) n += !line.empty() && line[0] != '#';
  return n;
}

TEST(CliRunOutput, CtrlCKeepsThePosesSoFarAndASecondRunIntoTheFolderIsRefused) {
  DLVINS_REQUIRE_SHARED();
  const fs::path out = t::makeTempDir("run_interrupt") / "out";
  const pid_t pid = startRun(out, "20");
  ASSERT_GT(pid, 0);
  // Wait for the first streamed poses, then try a second run into the same folder.
  const auto t0 = std::chrono::steady_clock::now();
  while (poseLines(out / "odometry.tum.part") < 20 && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(120))
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ASSERT_GE(poseLines(out / "odometry.tum.part"), 20u) << "no poses streamed";
  const CliRun second = t::runDlvins(fmt::format("run --dataset {} --out {} --duration 2",
                                                 (t::sharedDir() / "data/euroc_MH_01_easy_clip").string(), out.string()));
  EXPECT_NE(second.rc, 0);
  EXPECT_THAT(second.out, HasSubstr("another dlvins run"));
  ::kill(pid, SIGINT);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 130);
  // What was estimated until the signal: a trajectory that evaluates, a summary that says so.
  const std::size_t poses = poseLines(out / "odometry.tum");
  EXPECT_GE(poses, 20u);
  EXPECT_LT(poses, 380u);
  EXPECT_FALSE(fs::exists(out / "odometry.tum.part"));
  std::ifstream in(out / "summary.json");
  const auto summary = nlohmann::json::parse(in);
  EXPECT_TRUE(summary["interrupted"].get<bool>());
  EXPECT_EQ(summary["frames_processed"].get<std::size_t>(), poses);
  const CliRun ate = t::runDlvins(fmt::format("eval ate --gt {} --est {} --max-diff 0.05",
                                              (t::sharedDir() / "data/euroc_gt_tum/MH_01_easy.txt").string(),
                                              (out / "odometry.tum").string()));
  EXPECT_EQ(ate.rc, 0) << ate.out;
}

TEST(CliRunOutput, ARunWithoutPosesLeavesNoStaleTrajectoryAndAnUnwritableOutIsFoundFirst) {
  DLVINS_REQUIRE_SHARED();
  const fs::path out = t::makeTempDir("run_stale") / "out";
  const std::string data = (t::sharedDir() / "data/euroc_MH_01_easy_clip").string();
  CliRun r = t::runDlvins(fmt::format("run --dataset {} --out {} --duration 4", data, out.string()));
  ASSERT_EQ(r.rc, 0) << r.out;
  ASSERT_GT(poseLines(out / "odometry.tum"), 10u);
  // Half a second does not initialize: the previous trajectory must not pass for this run's.
  r = t::runDlvins(fmt::format("run --dataset {} --out {} --duration 0.5", data, out.string()));
  EXPECT_EQ(r.rc, 4) << r.out;
  EXPECT_THAT(r.out, HasSubstr("no pose estimated"));
  EXPECT_FALSE(fs::exists(out / "odometry.tum"));
  EXPECT_TRUE(fs::exists(out / "summary.json"));
  // An --out that cannot be a folder: refused before the dataset is read (no frames line).
  r = t::runDlvins(fmt::format("run --dataset {} --out /dev/null/out --duration 4", data));
  EXPECT_EQ(r.rc, 1);
  EXPECT_THAT(r.out, HasSubstr("/dev/null/out"));
  EXPECT_THAT(r.out, ::testing::Not(HasSubstr("frames in")));
}

TEST(CliRunOutput, SummaryRecordsProvenanceAndAProgressLineShowsOnATerminalOnly) {
  DLVINS_REQUIRE_SHARED();
  const fs::path out = t::makeTempDir("run_provenance") / "out";
  const std::string data = (t::sharedDir() / "data/euroc_MH_01_easy_clip").string();
  CliRun r = t::runDlvins(fmt::format("run --dataset {} --out {} --duration 3 --set tracker.max_features=150", data,
                                      out.string()));
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_THAT(r.out, ::testing::Not(HasSubstr("\r"))) << "no progress line into a pipe";
  std::ifstream in(out / "summary.json");
  const auto summary = nlohmann::json::parse(in);
  // CPU per stage thread: each busy for part of the run, none beyond one core.
  for (const char* stage : {"decode", "frontend", "estimator"}) {
    ASSERT_TRUE(summary["cpu"].contains(stage)) << stage;
    EXPECT_GT(summary["cpu"][stage]["cpu_s"].get<double>(), 0.0) << stage;
    EXPECT_LE(summary["cpu"][stage]["utilization"].get<double>(), 1.0) << stage;
  }
  const auto p = summary["provenance"];
  EXPECT_THAT(p["version"].get<std::string>(), HasSubstr("dlvins"));
  EXPECT_EQ(p["dataset"].get<std::string>(), data);
  EXPECT_THAT(p["command_line"].get<std::string>(), HasSubstr("tracker.max_features=150"));
  EXPECT_EQ(p["options"]["tracker.max_features"].get<std::string>(), "150");
  EXPECT_EQ(p["options"]["mode"].get<std::string>(), "stereo");
  EXPECT_EQ(p["options"]["frontend"].get<std::string>(), "gftt_lk");
  EXPECT_EQ(p["options"]["reader.end_s"].get<std::string>(), "3");
  // On a terminal (util-linux's script gives the run one) the line is rewritten in place.
  if (std::system("command -v script > /dev/null 2>&1") != 0) GTEST_SKIP() << "no `script` to give the run a terminal";
  const std::string bin = std::getenv("DLVINS_BINARY") ? std::getenv("DLVINS_BINARY") : DLVINS_BINARY_PATH;
  const auto tty = [&](const std::string& extra) {
    FILE* pipe = ::popen(fmt::format("script -qec \"{} run --dataset {} --out {} --duration 3{}\" /dev/null", bin, data,
                                     out.string(), extra)
                             .c_str(),
                         "r");
    std::string text;
    char buf[4096];
    while (pipe && std::fgets(buf, sizeof buf, pipe)) text += buf;
    if (pipe) ::pclose(pipe);
    return text;
  };
  const std::string shown = tty("");
  EXPECT_THAT(shown, HasSubstr("\rframe "));
  EXPECT_THAT(shown, HasSubstr("frames/s"));
  EXPECT_THAT(shown, ::testing::ContainsRegex("frame [0-9]+/61 "));  // 3 s of the 20 Hz clip, both ends
  EXPECT_THAT(tty(" --quiet"), ::testing::Not(HasSubstr("\rframe ")));
}

TEST(CliBadInput, HintsNameOnlyOptionsTheCommandHas) {
  DLVINS_REQUIRE_SHARED();
  const auto dir = t::makeTempDir("hints");
  // eval accepts --allow-duplicate-stamps and says so ...
  const auto dup = t::writeFile(dir / "dup.tum", "1.0 0 0 0 0 0 0 1\n1.0 0 0 0 0 0 0 1\n2.0 0 0 0 0 0 0 1\n");
  CliRun r = dlvins(fmt::format("eval ate --gt {} --est {}", dup.string(), dup.string()));
  EXPECT_NE(r.rc, 0);
  EXPECT_THAT(r.out, HasSubstr("--allow-duplicate-stamps"));
  // ... run does not: a repeated image stamp names the file and line, with no such hint.
  const fs::path mav0 = dir / "seq/mav0";
  const fs::path src = t::sharedDir() / "data/euroc_MH_01_easy_clip/mav0";
  fs::create_directories(mav0);
  for (const char* part : {"cam1", "imu0"}) fs::create_directory_symlink(src / part, mav0 / part);
  fs::create_directories(mav0 / "cam0");
  fs::create_directory_symlink(src / "cam0/data", mav0 / "cam0/data");
  fs::copy_file(src / "cam0/sensor.yaml", mav0 / "cam0/sensor.yaml");
  {
    std::ifstream in(src / "cam0/data.csv");
    std::ofstream out(mav0 / "cam0/data.csv");
    std::string line;
    for (int i = 0; i < 4 && std::getline(in, line); ++i) out << line << "\n";
    out << line << "\n";  // the third frame again
  }
  r = dlvins(fmt::format("run --dataset {} --out {}", mav0.parent_path().string(), (dir / "out").string()));
  EXPECT_EQ(r.rc, 1);
  EXPECT_THAT(r.out, HasSubstr("cam0/data.csv:5"));
  EXPECT_THAT(r.out, HasSubstr("duplicate timestamp"));
  EXPECT_THAT(r.out, ::testing::Not(HasSubstr("--allow-duplicate-stamps")));
  // A missing checkpoint (SuperPoint's official weights cannot be had offline) names --models-dir,
  // which run has, and the folder given there is the first place looked in.
  r = dlvins(fmt::format("run --dataset {} --out {} --frontend superpoint_lk --models-dir {}",
                         (t::sharedDir() / "data/euroc_MH_01_easy_clip").string(), (dir / "out2").string(),
                         (dir / "no_models").string()));
  EXPECT_EQ(r.rc, 1);
  EXPECT_THAT(r.out, HasSubstr("not found (looked for " + (dir / "no_models").string()));
  EXPECT_THAT(r.out, HasSubstr("--models-dir DIR"));
}

/// The clip's first `frames` stereo frames as a folder of links, with cam0's frame `broken`
/// replaced by a file that is not an image.
fs::path clipWithABrokenFrame(const std::string& tag, int frames, int broken) {
  const fs::path src = t::sharedDir() / "data/euroc_MH_01_easy_clip/mav0";
  const fs::path dst = t::makeTempDir(tag) / "seq/mav0";
  for (const char* cam : {"cam0", "cam1"}) {
    fs::create_directories(dst / cam / "data");
    fs::copy_file(src / cam / "sensor.yaml", dst / cam / "sensor.yaml");
    std::ifstream in(src / cam / "data.csv");
    std::ofstream out(dst / cam / "data.csv");
    std::string line;
    int row = 0;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#') {
        out << line << "\n";
        continue;
      }
      if (row >= frames) break;
      const std::string file = line.substr(line.find(',') + 1);
      if (std::string(cam) == "cam0" && row == broken)
        t::writeFile(dst / cam / "data" / file, "not a PNG: a file damaged on its way\n");
      else
        fs::create_symlink(src / cam / "data" / file, dst / cam / "data" / file);
      out << line << "\n";
      ++row;
    }
  }
  fs::create_directories(dst / "imu0");
  fs::copy_file(src / "imu0/data.csv", dst / "imu0/data.csv");
  fs::copy_file(src / "imu0/sensor.yaml", dst / "imu0/sensor.yaml");
  return dst.parent_path();
}

TEST(CliBadInput, AnUndecodableFrameIsACountedSkipNamingItsFileUpToTheLimit) {
  DLVINS_REQUIRE_SHARED();
  const fs::path seq = clipWithABrokenFrame("bad_frame", 100, 60);
  const fs::path out = seq.parent_path() / "out";
  CliRun r = t::runDlvins(fmt::format("run --dataset {} --out {}", seq.string(), out.string()));
  ASSERT_EQ(r.rc, 0) << r.out;
  std::ifstream in(out / "summary.json");
  const auto summary = nlohmann::json::parse(in);
  EXPECT_EQ(summary["bad_frames"].get<int>(), 1);
  ASSERT_EQ(summary["bad_frame_list"].size(), 1u);
  EXPECT_THAT(summary["bad_frame_list"][0].get<std::string>(), HasSubstr("cam0/data/"));
  EXPECT_EQ(summary["frames_in"].get<int>() + summary["bad_frames"].get<int>(), 100);  // the frames tracked + skipped
  // The skipped frame has no pose; the others do once initialized.
  std::ifstream tum(out / "odometry.tum");
  int poses = 0;
  for (std::string line; std::getline(tum, line);) poses += !line.empty() && line[0] != '#';
  EXPECT_GT(poses, 50);
  EXPECT_LE(poses, 99);
  // With no skips allowed the same frame stops the run, naming the file.
  r = t::runDlvins(fmt::format("run --dataset {} --out {} --set max_bad_frames=0", seq.string(), out.string()));
  EXPECT_EQ(r.rc, 1);
  EXPECT_THAT(r.out, HasSubstr("cam0/data/"));
}

TEST(CliBadInput, EmptyOverlapStillWritesTheFailedJson) {
  const auto dir = t::makeTempDir("cli");
  const auto a = t::writeFile(dir / "a.tum", "1.0 0 0 0 0 0 0 1\n2.0 1 0 0 0 0 0 1\n");
  const auto b = t::writeFile(dir / "b.tum", "50.0 0 0 0 0 0 0 1\n51.0 1 0 0 0 0 0 1\n");
  const CliRun r = dlvins("eval ate --gt " + a.string() + " --est " + b.string() + " --json " + (dir / "r.json").string());
  EXPECT_NE(r.rc, 0);
  std::ifstream in(dir / "r.json");
  const auto j = nlohmann::json::parse(in);
  EXPECT_TRUE(j["failed"].get<bool>());
  EXPECT_EQ(j["pairs"], 0);
}

// A result that fails the paper's rule (RMSE above 5 % of the path) exits 3, unless the script
// asks to read the JSON instead.
TEST(CliBadInput, FailedAteExitsNonZeroUnlessAskedNotTo) {
  const auto dir = t::makeTempDir("cli");
  std::string gt, good, bad;
  for (int k = 0; k < 20; ++k) {
    // An arc of 3.8 m; the estimates wobble 1 mm / 0.5 m off it.
    const double x = std::cos(0.2 * k), y = std::sin(0.2 * k), wobble = (k % 2 == 0 ? 1.0 : -1.0);
    gt += fmt::format("{} {} {} 0 0 0 0 1\n", k, x, y);
    good += fmt::format("{} {} {} {} 0 0 0 1\n", k, x, y, 0.001 * wobble);
    bad += fmt::format("{} {} {} {} 0 0 0 1\n", k, x, y, 0.5 * wobble);
  }
  const auto g = t::writeFile(dir / "gt.tum", gt), ok = t::writeFile(dir / "ok.tum", good),
             ko = t::writeFile(dir / "ko.tum", bad);
  const CliRun fine = dlvins("eval ate --gt " + g.string() + " --est " + ok.string());
  EXPECT_EQ(fine.rc, 0) << fine.out;
  EXPECT_THAT(fine.out, HasSubstr("| ok"));
  const CliRun failed = dlvins("eval ate --gt " + g.string() + " --est " + ko.string());
  EXPECT_EQ(failed.rc, 3) << failed.out;
  EXPECT_THAT(failed.out, HasSubstr("FAILED: "));
  const CliRun kept = dlvins("eval ate --keep-exit-zero --gt " + g.string() + " --est " + ko.string());
  EXPECT_EQ(kept.rc, 0) << kept.out;
  EXPECT_THAT(kept.out, HasSubstr("FAILED: "));
}

}  // namespace

namespace {

// ---- learned models: dlvins models / extract / bench extract ----

TEST(CliModels, ListsKnownModelsWithUrlsAndVerifiesPresentOnes) {
  const auto dir = t::makeTempDir("cli_models");
  const CliRun r = dlvins("models --models-dir " + dir.string());
  for (const char* name : {"superpoint", "aliked-t16", "aliked-n16", "aliked-n16rot", "aliked-n32", "xfeat", "raco",
                           "lighterglue", "anyloc-vlad"})
    EXPECT_THAT(r.out, HasSubstr(name));
  EXPECT_THAT(r.out, HasSubstr("https://github.com/cvg/RaCo"));
  EXPECT_THAT(r.out, HasSubstr(dir.string())) << "the roots searched are listed";
  if (!t::sharedDir().empty()) {
    EXPECT_EQ(r.rc, 0) << r.out;
    EXPECT_THAT(r.out, HasSubstr("(match)"));
  }
  // A corrupt file where xfeat is looked for first: reported, exit 1.
  t::writeFile(dir / "xfeat/xfeat.pt", "garbage");
  const CliRun bad = dlvins("models --models-dir " + dir.string());
  EXPECT_EQ(bad.rc, 1) << bad.out;
  EXPECT_THAT(bad.out, HasSubstr((dir / "xfeat/xfeat.pt").string()));
}

TEST(CliExtract, BadCheckpointExitsOneNamingTheFile) {
  DLVINS_REQUIRE_SHARED();
  const auto dir = t::makeTempDir("cli_extract_bad");
  t::writeFile(dir / "xfeat/xfeat.pt", "PK\x03\x04 truncated zip");
  const std::string image = (t::sharedDir() / "data/euroc_MH_01_easy_clip/mav0/cam0/data/1403636584763555584.png").string();
  const CliRun r = dlvins("extract --extractor xfeat --image " + image + " --models-dir " + dir.string());
  EXPECT_EQ(r.rc, 1) << r.out;
  EXPECT_THAT(r.out, HasSubstr("error:"));
  EXPECT_THAT(r.out, HasSubstr((dir / "xfeat/xfeat.pt").string()));
  const CliRun unknown = dlvins("extract --extractor nosuch --image " + image);
  EXPECT_EQ(unknown.rc, 1);
  EXPECT_THAT(unknown.out, HasSubstr("xfeat")) << "known names are listed";
  const CliRun missing = dlvins("extract --extractor xfeat --image " + (dir / "none.png").string());
  EXPECT_EQ(missing.rc, 1);
  EXPECT_THAT(missing.out, HasSubstr("none.png"));
}

TEST(CliExtract, WritesOneRowPerKeypointInImagePixels) {
  DLVINS_REQUIRE_SHARED();
  const auto dir = t::makeTempDir("cli_extract");
  const std::string image = (t::sharedDir() / "data/euroc_MH_01_easy_clip/mav0/cam0/data/1403636584763555584.png").string();
  EXPECT_THAT(dlvins("extract --help").out, HasSubstr("centre of the top-left pixel"));
  for (const std::string extra : {"", " --official-preprocessing"}) {
    const CliRun r = dlvins("extract --extractor xfeat --max-keypoints 160 --image " + image + " --out " +
                            (dir / "k.csv").string() + extra);
    ASSERT_EQ(r.rc, 0) << r.out;
    std::ifstream in(dir / "k.csv");
    std::string header, line;
    std::getline(in, header);
    EXPECT_EQ(header.substr(0, 15), "x,y,score,d0,d1");
    EXPECT_THAT(header, HasSubstr(",d63"));
    int rows = 0;
    while (std::getline(in, line)) {
      ++rows;
      double x = -1, y = -1;
      ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%lf", &x, &y), 2);
      EXPECT_TRUE(x >= 0 && x <= 751 && y >= 0 && y <= 479) << line;
      EXPECT_EQ(std::count(line.begin(), line.end(), ','), 2 + 64);
    }
    EXPECT_EQ(rows, 160);
  }
}

TEST(CliBench, ExtractWritesJson) {
  DLVINS_REQUIRE_SHARED();
  const auto dir = t::makeTempDir("cli_bench");
  const std::string images = (t::sharedDir() / "data/euroc_MH_01_easy_clip/mav0/cam0/data").string();
  const CliRun r = dlvins("bench extract --extractor gftt --images " + images + " --frames 3 --json " +
                          (dir / "b.json").string());
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("median"));
  std::ifstream in(dir / "b.json");
  const auto j = nlohmann::json::parse(in);
  for (const char* key : {"median_ms", "p90_ms", "peak_rss_mb", "frames"}) EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["frames"], 3);
  EXPECT_LE(j["median_ms"].get<double>(), j["p90_ms"].get<double>());
  EXPECT_NE(dlvins("bench extract --extractor gftt --images " + (dir / "nope").string()).rc, 0);
}

/// Reads `dlvins match` output rows (i, j).
std::vector<std::pair<int, int>> readMatches(const fs::path& file) {
  std::ifstream in(file);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "i,j,score");
  std::vector<std::pair<int, int>> out;
  while (std::getline(in, line)) {
    int i = -1, j = -1;
    double score = -1;
    EXPECT_EQ(std::sscanf(line.c_str(), "%d,%d,%lf", &i, &j, &score), 3) << line;
    EXPECT_TRUE(score >= 0.0 && score <= 1.0) << line;
    out.emplace_back(i, j);
  }
  return out;
}

TEST(CliMatch, FeaturesMatchThemselvesOneToOne) {
  DLVINS_REQUIRE_SHARED();
  const auto dir = t::makeTempDir("cli_match");
  const std::string image = (t::sharedDir() / "data/euroc_MH_01_easy_clip/mav0/cam0/data/1403636584763555584.png").string();
  const std::string a = (dir / "a.csv").string();
  ASSERT_EQ(dlvins("extract --extractor xfeat --max-keypoints 200 --image " + image + " --out " + a).rc, 0);
  const CliRun r = dlvins("match --matcher nn --features0 " + a + " --features1 " + a +
                          " --image-size 752x480 --out " + (dir / "m.csv").string());
  ASSERT_EQ(r.rc, 0) << r.out;
  const auto m = readMatches(dir / "m.csv");
  // Identical descriptors: each keypoint is its own nearest neighbour at distance 0, so every
  // keypoint matches itself (XFeat's 200 strongest have distinct descriptors).
  EXPECT_GE(m.size(), 195u);
  for (const auto& [i, j] : m) EXPECT_EQ(i, j);
}

TEST(CliMatch, BadInputNamesTheFileLineAndField) {
  DLVINS_REQUIRE_SHARED();
  const auto dir = t::makeTempDir("cli_match_bad");
  const std::string image = (t::sharedDir() / "data/euroc_MH_01_easy_clip/mav0/cam0/data/1403636584763555584.png").string();
  const std::string a = (dir / "a.csv").string();
  ASSERT_EQ(dlvins("extract --extractor xfeat --max-keypoints 50 --image " + image + " --out " + a).rc, 0);
  const std::string both = " --features0 " + a + " --features1 " + a;
  // Keypoints outside the given image size.
  const CliRun small = dlvins("match --matcher nn" + both + " --image-size 200x100");
  EXPECT_EQ(small.rc, 1) << small.out;
  EXPECT_THAT(small.out, HasSubstr(a + ":"));
  EXPECT_THAT(small.out, HasSubstr("--image-size"));
  EXPECT_EQ(dlvins("match --matcher nn" + both + " --image-size 752").rc, 1);
  // A broken number names its line and column.
  t::writeFile(dir / "bad.csv", "x,y,score,d0,d1\n1,2,0.5,0.6,0.8\n3,oops,0.5,0.6,0.8\n");
  const CliRun bad =
      dlvins("match --matcher nn --features0 " + (dir / "bad.csv").string() + " --features1 " + a + " --image-size 752x480");
  EXPECT_EQ(bad.rc, 1);
  EXPECT_THAT(bad.out, HasSubstr("bad.csv:3"));
  EXPECT_THAT(bad.out, HasSubstr("'y'"));
  // Descriptor sizes that differ are an error; one keypoint is an empty match set.
  t::writeFile(dir / "one.csv", "x,y,score,d0,d1\n1,2,0.5,0.6,0.8\n");
  EXPECT_EQ(dlvins("match --matcher nn --features0 " + (dir / "one.csv").string() + " --features1 " + a +
                   " --image-size 752x480 --out " + (dir / "m1.csv").string())
                .rc,
            0);
  EXPECT_TRUE(readMatches(dir / "m1.csv").empty());
  t::writeFile(dir / "two.csv", "x,y,score,d0,d1\n1,2,0.5,0.6,0.8\n5,6,0.5,0.8,0.6\n");
  const CliRun dims = dlvins("match --matcher nn --features0 " + (dir / "two.csv").string() + " --features1 " + a +
                             " --image-size 752x480");
  EXPECT_EQ(dims.rc, 1);
  EXPECT_THAT(dims.out, HasSubstr("descriptor sizes"));
  EXPECT_EQ(dlvins("match --matcher nosuch" + both + " --image-size 752x480").rc, 1);
}

TEST(CliBench, MatchWritesJson) {
  const auto dir = t::makeTempDir("cli_bench_match");
  const CliRun r = dlvins("bench match --matcher nn --extractor xfeat --keypoints 128 --runs 5 --json " +
                          (dir / "m.json").string());
  ASSERT_EQ(r.rc, 0) << r.out;
  std::ifstream in(dir / "m.json");
  const auto j = nlohmann::json::parse(in);
  for (const char* key : {"median_ms", "p90_ms", "mean_layers", "mean_matches"}) EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_LE(j["median_ms"].get<double>(), j["p90_ms"].get<double>());
}

TEST(CliEvalLoops, VerifiedEdgesAreCheckedAgainstTheGroundTruth) {
  const fs::path dir = t::makeTempDir("cli_eval_loops");
  // Ground truth: a body moving along x at 1 m/s, turning about z by 0.1 rad/s (TUM: t x y z qx qy qz qw).
  {
    std::ofstream gt(dir / "gt.tum");
    for (int k = 0; k <= 100; ++k) {
      const double t = 0.1 * k, half = 0.05 * t;
      gt << fmt::format("{:.1f} {} 0 0 0 0 {} {}\n", t, t, std::sin(half), std::cos(half));
    }
  }
  // Candidate at 1 s, query at 3 s: truth T_c_q = yaw 0.2, position (2, 0, 0) rotated by -0.1 rad.
  const double yaw_c = 0.1, dyaw = 0.2;
  const double tx = 2.0 * std::cos(yaw_c), ty = -2.0 * std::sin(yaw_c);
  const std::string header = "t_query_ns,t_candidate_ns,similarity,matches,inliers_f,inliers_pnp,accepted,reason,"
                             "tx_m,ty_m,tz_m,qw,qx,qy,qz\n";
  {
    std::ofstream csv(dir / "loops.csv");
    csv << header;
    csv << fmt::format("3000000000,1000000000,0.2,80,70,60,1,accepted,{},{},0,{},0,0,{}\n", tx, ty, std::cos(dyaw / 2),
                       std::sin(dyaw / 2));
    csv << "5000000000,1000000000,0.1,50,40,30,1,accepted,0.5,0,0,1,0,0,0\n";  // wrong edge: 4 m off
    csv << "6000000000,2000000000,0.1,10,0,0,0,few_matches,,,,,,,\n";
  }
  const CliRun r = dlvins("eval loops --gt " + (dir / "gt.tum").string() + " --loops " + (dir / "loops.csv").string() +
                          " --json " + (dir / "e.json").string());
  ASSERT_EQ(r.rc, 0) << r.out;
  std::ifstream in(dir / "e.json");
  const auto j = nlohmann::json::parse(in);
  EXPECT_EQ(j["candidates"], 3);
  EXPECT_EQ(j["accepted"], 2);
  EXPECT_EQ(j["accepted_true"], 1);
  EXPECT_EQ(j["accepted_false"], 1);
  EXPECT_LT(j["loops"][0]["edge_error_m"].get<double>(), 1e-6);
  EXPECT_NEAR(j["loops"][1]["edge_error_m"].get<double>(), 3.5, 0.2);
  // A bad value names the file, line and field.
  {
    std::ofstream csv(dir / "bad.csv");
    csv << header << "3000000000,1000000000,0.2,80,70,60,2,accepted,0,0,0,1,0,0,0\n";
  }
  const CliRun bad = dlvins("eval loops --gt " + (dir / "gt.tum").string() + " --loops " + (dir / "bad.csv").string());
  EXPECT_NE(bad.rc, 0);
  EXPECT_THAT(bad.out, HasSubstr("bad.csv:2: field 'accepted'")) << bad.out;
}

}  // namespace
