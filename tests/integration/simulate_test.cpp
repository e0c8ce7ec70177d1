// dlvins simulate end to end: the written folder is a complete EuRoC/ASL sequence with the same
// layout as the real EuRoC files, readable by our reader, with ground truth consistent with the IMU.
#include <algorithm>
#include <fstream>

#include <unistd.h>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "dlvins/camera/camera_yaml.h"
#include "dlvins/core/error.h"
#include "dlvins/core/so3.h"
#include "dlvins/io/euroc/euroc_reader.h"
#include "dlvins/io/trajectory_io.h"
#include "dlvins/sim/sequence_writer.h"
#include "support/test_paths.h"

namespace dlvins::sim {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;
namespace t = dlvins::testing;

SimulationOptions shortRun(double duration_s) {
  SimulationOptions o;
  o.motion.preset = "handheld";
  o.motion.duration_s = duration_s;
  o.seed = 7;
  return o;
}

std::string firstLine(const fs::path& p) {
  std::ifstream in(p);
  std::string line;
  std::getline(in, line);
  return line;
}

std::size_t columns(const fs::path& p) {
  std::ifstream in(p);
  std::string line;
  while (std::getline(in, line))
    if (!line.empty() && line[0] != '#') return static_cast<std::size_t>(std::count(line.begin(), line.end(), ',')) + 1;
  return 0;
}

class SimulatedSequence : public ::testing::Test {
 protected:
  // One sequence per test process (ctest runs each test in its own process, in parallel).
  static void SetUpTestSuite() {
    dir_ = new fs::path(fs::temp_directory_path() / "dlvins_tests" / ("simulated_sequence_" + std::to_string(::getpid())));
    fs::remove_all(*dir_);
    try {
      report_ = new SimulationReport(simulateSequence(*dir_ / "seq", shortRun(3.0)));
    } catch (const std::exception& e) {
      *setup_error_ = e.what();
    }
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
    delete report_;
    report_ = nullptr;
  }
  // A failed simulation must fail every test, not skip them.
  void SetUp() override { ASSERT_NE(report_, nullptr) << "simulation failed: " << *setup_error_; }
  static fs::path* dir_;
  static SimulationReport* report_;
  static std::string* setup_error_;
};
fs::path* SimulatedSequence::dir_ = nullptr;
SimulationReport* SimulatedSequence::report_ = nullptr;
std::string* SimulatedSequence::setup_error_ = new std::string;

TEST_F(SimulatedSequence, OurReaderReadsItCompletely) {
  io::EurocReader reader(*dir_ / "seq");
  ASSERT_EQ(reader.cameras().size(), 2u);
  EXPECT_EQ(reader.frameCount(), 61u);  // 3 s at 20 Hz, both ends included
  EXPECT_EQ(report_->frames, 61u);
  EXPECT_EQ(reader.imuSamples().size(), 601u);
  const auto gt = reader.groundTruth();
  ASSERT_TRUE(gt.has_value());
  ASSERT_TRUE(gt->states.has_value()) << "17-column ground truth";
  EXPECT_EQ(gt->size(), 601u);
  // Calibration written = calibration built in.
  const auto builtin = builtinCameras("euroc", true);
  EXPECT_EQ(reader.cameras()[1].model->parameters(), builtin[1].model->parameters());
  EXPECT_LT((reader.cameras()[1].T_B_C.matrix() - builtin[1].T_B_C.matrix()).norm(), 1e-12);
  // Images decode at the calibrated size and carry texture.
  while (auto m = reader.next()) {
    if (const auto* f = std::get_if<ImageFrame>(&*m)) {
      const Image8U& img = f->images[1].get();
      EXPECT_EQ(img.width, 752);
      EXPECT_EQ(img.height, 480);
      break;
    }
  }
}

TEST_F(SimulatedSequence, LayoutMatchesTheRealEurocFiles) {
  DLVINS_REQUIRE_SHARED();
  const fs::path real = t::sharedDir() / "data/euroc_MH_01_easy_clip/mav0";
  const fs::path ours = *dir_ / "seq/mav0";
  for (const char* f : {"cam0/data.csv", "cam1/data.csv", "imu0/data.csv"}) {
    EXPECT_EQ(firstLine(ours / f), firstLine(real / f)) << f;
    EXPECT_EQ(columns(ours / f), columns(real / f)) << f;
  }
  EXPECT_EQ(columns(ours / "state_groundtruth_estimate0/data.csv"), 17u);
  EXPECT_TRUE(fs::exists(ours / "body.yaml"));
  // Image names are <stamp>.png inside data/, as in EuRoC.
  std::ifstream csv(ours / "cam0/data.csv");
  std::string line;
  std::getline(csv, line);
  std::getline(csv, line);
  const auto comma = line.find(',');
  EXPECT_EQ(line.substr(comma + 1), line.substr(0, comma) + ".png");
  EXPECT_TRUE(fs::exists(ours / "cam0/data" / line.substr(comma + 1)));
  // sensor.yaml: the same keys in the same order as the real file.
  const auto keys = [](const fs::path& p) {
    std::vector<std::string> out;
    std::ifstream in(p);
    std::string l;
    while (std::getline(in, l))
      if (!l.empty() && l[0] != '#' && l[0] != ' ' && l.find(':') != std::string::npos) out.push_back(l.substr(0, l.find(':')));
    return out;
  };
  EXPECT_EQ(keys(ours / "cam0/sensor.yaml"), keys(real / "cam0/sensor.yaml"));
  EXPECT_EQ(keys(ours / "imu0/sensor.yaml"), keys(real / "imu0/sensor.yaml"));
}

TEST_F(SimulatedSequence, GroundTruthVelocityIsTheDerivativeOfPosition) {
  const io::Trajectory gt = io::readTrajectory(*dir_ / "seq/mav0/state_groundtruth_estimate0/data.csv");
  double worst = 0.0;
  for (std::size_t i = 1; i + 1 < gt.size(); ++i) {
    const Eigen::Vector3d v_num = (gt.poses[i + 1].translation() - gt.poses[i - 1].translation()) / 0.01;
    worst = std::max(worst, (v_num - gt.states->velocity[i]).norm());
  }
  // Central differences at 200 Hz: O(dt^2 * jerk) ~ 1e-4 m/s for this motion.
  EXPECT_LT(worst, 2e-3);
}

TEST_F(SimulatedSequence, SameSeedSameImages) {
  const fs::path again = *dir_ / "again";
  simulateSequence(again, shortRun(3.0));
  for (const char* f : {"cam0/data/1500000000000000000.png", "cam1/data/1500000001000000000.png", "imu0/data.csv"}) {
    std::ifstream a(*dir_ / "seq/mav0" / f, std::ios::binary), b(again / "mav0" / f, std::ios::binary);
    const std::string sa((std::istreambuf_iterator<char>(a)), {}), sb((std::istreambuf_iterator<char>(b)), {});
    EXPECT_FALSE(sa.empty()) << f;
    EXPECT_EQ(sa, sb) << f;
  }
}

TEST(SimulateTimeOffset, ImagesTakenAtImuTimeTAreStampedTMinusTheOffset) {
  // Convention image stamp + td = IMU time. The same motion and seed with td = 0 gives the
  // images at their IMU times: with td the same images appear under stamps shifted by -td, the
  // IMU and the ground truth are unchanged, and frames whose stamp would leave the IMU span go.
  const fs::path dir = t::makeTempDir("simulate");
  simulateSequence(dir / "zero", shortRun(1.0));
  const auto read = [](const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), {});
  };
  const auto stamps = [](const fs::path& seq) {
    std::vector<Timestamp> out;
    std::ifstream in(seq / "mav0/cam0/data.csv");
    std::string line;
    while (std::getline(in, line))
      if (!line.empty() && line[0] != '#') out.push_back(std::stoll(line.substr(0, line.find(','))));
    return out;
  };
  const std::vector<Timestamp> zero = stamps(dir / "zero");
  ASSERT_EQ(zero.size(), 21u);
  for (const double td : {0.015, -0.010}) {
    SimulationOptions o = shortRun(1.0);
    o.time_offset_s = td;
    const fs::path seq = dir / (td > 0 ? "late" : "early");
    simulateSequence(seq, o);
    const Timestamp td_ns = fromSeconds(td);
    const std::vector<Timestamp> shifted = stamps(seq);
    // td > 0: the first image would be stamped before the first IMU sample; td < 0: the last after the last.
    ASSERT_EQ(shifted.size(), 20u) << td;
    const std::size_t first = td > 0 ? 1 : 0;
    for (std::size_t k = 0; k < shifted.size(); ++k) {
      const Timestamp imu_time = zero[k + first];
      ASSERT_EQ(shifted[k], imu_time - td_ns) << td << " frame " << k;
      for (const char* cam : {"cam0", "cam1"}) {
        const std::string a = read(seq / "mav0" / cam / "data" / fmt::format("{}.png", shifted[k]));
        ASSERT_FALSE(a.empty()) << cam << " " << shifted[k];
        EXPECT_EQ(a, read(dir / "zero/mav0" / cam / "data" / fmt::format("{}.png", imu_time))) << td << " " << cam << " " << k;
      }
    }
    for (const char* f : {"imu0/data.csv", "state_groundtruth_estimate0/data.csv"})
      EXPECT_EQ(read(seq / "mav0" / f), read(dir / "zero/mav0" / f)) << f;
    EXPECT_EQ(io::EurocReader(seq).frameCount(), 20u);
  }
  SimulationOptions bad = shortRun(1.0);
  bad.time_offset_s = 2.0;
  try {
    simulateSequence(dir / "bad", bad);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().field, "--time-offset");
  }
}

std::string readBytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

TEST(SimulateImuPose, AnExplicitIdentityWritesTheSameFilesAsTheDefault) {
  // Noisy IMU (noise and bias streams matter), "-0" spelled too: every file is byte-identical.
  const fs::path dir = t::makeTempDir("simulate");
  SimulationOptions o = shortRun(1.0);
  o.stereo = false;
  simulateSequence(dir / "default", o);
  o.T_B_I = parsePoseXyzRpyDeg("0, 0, -0, 0, -0, 0");
  simulateSequence(dir / "identity", o);
  std::size_t files = 0;
  for (const auto& entry : fs::recursive_directory_iterator(dir / "default")) {
    if (!entry.is_regular_file()) continue;
    const fs::path rel = fs::relative(entry.path(), dir / "default");
    EXPECT_EQ(readBytes(entry.path()), readBytes(dir / "identity" / rel)) << rel;
    ++files;
  }
  EXPECT_GT(files, 25u);
}

TEST(SimulateImuPose, OffsetImuSamplesAreTheDerivativesOfTheImuPoseAndTheRestStaysInTheBody) {
  const fs::path dir = t::makeTempDir("simulate");
  SimulationOptions o = shortRun(1.0);
  o.motion.preset = "aerial_fast";  // moving from the start (the hand-held preset starts at rest)
  o.imu.noise_free = true;
  simulateSequence(dir / "body", o);
  // translation (0.1, -0.05, 0.2) m, roll 20, pitch -10, yaw 30 deg; R = Rz(yaw) Ry(pitch) Rx(roll).
  o.T_B_I = parsePoseXyzRpyDeg("0.1,-0.05,0.2,20,-10,30");
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(30 * M_PI / 180, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(-10 * M_PI / 180, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(20 * M_PI / 180, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  EXPECT_LT((o.T_B_I.rotation() - R).norm(), 1e-15);
  EXPECT_EQ(o.T_B_I.translation(), Eigen::Vector3d(0.1, -0.05, 0.2));
  const SE3 T_B_I(R, Eigen::Vector3d(0.1, -0.05, 0.2));
  simulateSequence(dir / "imu", o);

  // sensor.yaml T_BS round-trips through our reader.
  io::EurocReader reader(dir / "imu");
  EXPECT_LT((reader.imu().T_B_I.matrix() - T_B_I.matrix()).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_EQ(io::EurocReader(dir / "body").imu().T_B_I.matrix(), Eigen::Matrix4d::Identity());

  // The IMU samples are the derivatives of T_W_I(t) = T_W_B(t) T_B_I: central differences of the
  // poses alone, T_W_B from the motion rebuilt from the same options (checked against the written
  // ground truth at every IMU stamp), away from the knots where the jerk jumps.
  const Motion motion = buildMotion(o.motion);
  const auto gt = reader.groundTruth();
  ASSERT_TRUE(gt.has_value());
  const std::vector<ImuSample>& imu = reader.imuSamples();
  ASSERT_EQ(imu.size(), gt->size());
  const Eigen::Vector3d g_W(0, 0, -o.imu.gravity);
  const Timestamp hw = 100'000, h = 1'000'000;  // first difference 0.1 ms, second 1 ms (rounding)
  const double hws = toSeconds(hw), hs = toSeconds(h);
  double worst_gt = 0.0, worst_w = 0.0, worst_a = 0.0, lever = 0.0;
  std::size_t checked = 0;
  for (std::size_t k = 0; k < imu.size(); ++k) {
    const Timestamp t = imu[k].t_ns;
    ASSERT_EQ(gt->stamps[k], t);
    worst_gt = std::max(worst_gt, (gt->poses[k].matrix() - motion.spline.pose(t).matrix()).cwiseAbs().maxCoeff());
    const Timestamp u = (t - motion.spline.beginTime()) % motion.spline.knotSpacing();
    if (t - h < motion.begin_ns || t + h > motion.end_ns || u < 2 * h || u > motion.spline.knotSpacing() - 2 * h)
      continue;
    const SE3 a = motion.spline.pose(t - h) * T_B_I, b = motion.spline.pose(t) * T_B_I,
              c = motion.spline.pose(t + h) * T_B_I;
    const SE3 aw = motion.spline.pose(t - hw) * T_B_I, cw = motion.spline.pose(t + hw) * T_B_I;
    const Eigen::Vector3d w_num = so3::log(aw.quaternion().conjugate() * cw.quaternion()) / (2 * hws);
    const Eigen::Vector3d f_num =
        b.rotation().transpose() * ((c.translation() - 2 * b.translation() + a.translation()) / (hs * hs) - g_W);
    worst_w = std::max(worst_w, (imu[k].gyr - w_num).norm());
    worst_a = std::max(worst_a, (imu[k].acc - f_num).norm());
    // Rotating the body-frame signal alone is not enough: the lever arm shows.
    const Eigen::Vector3d f_rotated_only =
        T_B_I.rotation().transpose() *
        (motion.spline.pose(t).rotation().transpose() * (motion.spline.sample(t).a_W - g_W));
    lever = std::max(lever, (imu[k].acc - f_rotated_only).norm());
    ++checked;
  }
  EXPECT_GT(checked, 150u);
  EXPECT_LT(worst_gt, 1e-6) << "ground truth is the body pose";
  EXPECT_LT(worst_w, 1e-8) << "gyro [rad/s]";           // measured 6e-10
  EXPECT_LT(worst_a, 1e-6) << "accelerometer [m/s^2]";  // measured 1.2e-8
  EXPECT_GT(lever, 0.01);

  // Cameras, images and ground truth are those of the body: the same files as without the offset.
  for (const char* f : {"cam0/sensor.yaml", "cam1/sensor.yaml", "cam0/data.csv", "cam1/data/1500000000500000000.png",
                        "state_groundtruth_estimate0/data.csv"})
    EXPECT_EQ(readBytes(dir / "imu/mav0" / f), readBytes(dir / "body/mav0" / f)) << f;
  EXPECT_NE(readBytes(dir / "imu/mav0/imu0/data.csv"), readBytes(dir / "body/mav0/imu0/data.csv"));
}

TEST(SimulateImuPose, BadImuPoseNamesTheOption) {
  for (const char* bad :
       {"", "1,2,3", "1,2,3,4,5,6,7", "0,0,0,0,0,x", "0,0,0,0,,0", "0,0,0,0,0,nan", "1e999,0,0,0,0,0"}) {
    try {
      parsePoseXyzRpyDeg(bad);
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const InputError& e) {
      EXPECT_EQ(e.where().field, "--imu-pose") << bad;
      EXPECT_THAT(e.what(), HasSubstr("x,y,z,roll_deg,pitch_deg,yaw_deg")) << bad;
    }
  }
  const SE3 p = parsePoseXyzRpyDeg(" 1.5, -2, 3e-1 ,90, 0, 0");
  EXPECT_EQ(p.translation(), Eigen::Vector3d(1.5, -2, 0.3));
  EXPECT_LT((p.rotation() * Eigen::Vector3d::UnitY() - Eigen::Vector3d::UnitZ()).norm(), 1e-15) << "roll about x";
  const SE3 yaw = parsePoseXyzRpyDeg("0,0,0,0,0,90");
  EXPECT_LT((yaw.rotation() * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 1e-15) << "yaw about z";
}

TEST(SimulateRealProfiles, ThreeRealMotionsGiveReadableSequencesThatFollowThem) {
  DLVINS_REQUIRE_SHARED();
  const fs::path data = t::sharedDir() / "data";
  const fs::path dir = t::makeTempDir("simulate");
  struct Case {
    fs::path profile;
    double start_s;
  };
  for (const Case& c : {Case{data / "euroc_gt_tum/MH_01_easy.txt", 45.0},
                        Case{data / "motion_profiles/tum_vi/dataset-room1_512_16.txt", 20.0},
                        Case{data / "motion_profiles/openvins_sim/udel_gore.txt", 30.0}}) {
    SimulationOptions o;
    o.motion.profile = c.profile.string();
    o.motion.start_s = c.start_s;
    o.motion.duration_s = 2.0;
    o.stereo = false;
    const fs::path out = dir / c.profile.stem();
    simulateSequence(out, o);
    io::EurocReader reader(out);
    EXPECT_EQ(reader.frameCount(), 41u) << c.profile;
    EXPECT_EQ(reader.cameras().size(), 1u);
    const io::Trajectory gt = *reader.groundTruth();
    const io::Trajectory profile = io::readTrajectory(c.profile);
    // Ground truth stamps are the profile's own clock, and poses follow the profile.
    double worst = 0.0;
    for (std::size_t i = 0; i < gt.size(); i += 20) {
      const auto it = std::lower_bound(profile.stamps.begin(), profile.stamps.end(), gt.stamps[i]);
      if (it == profile.stamps.end()) continue;
      const auto j = static_cast<std::size_t>(it - profile.stamps.begin());
      if (std::llabs(profile.stamps[j] - gt.stamps[i]) > 5'000'000) continue;
      worst = std::max(worst, (profile.poses[j].translation() - gt.poses[i].translation()).norm());
    }
    EXPECT_LT(worst, 0.05) << c.profile;
    EXPECT_GE(gt.stamps.front(), profile.stamps.front());
  }
}

TEST(SimulateBadInput, ClearErrorsAndNothingHalfWritten) {
  const fs::path dir = t::makeTempDir("simulate");
  SimulationOptions o = shortRun(1.0);
  o.world.name = "moon";
  try {
    simulateSequence(dir / "seq", o);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().field, "--world");
  }
  o = shortRun(1.0);
  o.camera = "pinhole-xyz";
  EXPECT_THROW(simulateSequence(dir / "seq", o), InputError);
  // A folder with someone else's files is not replaced.
  t::writeFile(dir / "precious/notes.txt", "keep me");
  try {
    simulateSequence(dir / "precious", shortRun(1.0));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("refusing to replace"));
  }
  EXPECT_TRUE(fs::exists(dir / "precious/notes.txt"));
  // An unwritable place.
  t::writeFile(dir / "a_file", "x");
  EXPECT_THROW(simulateSequence(dir / "a_file" / "seq", shortRun(1.0)), InputError);
  // A failure halfway (textures folder without images) leaves no sequence and no temporary folder.
  o = shortRun(1.0);
  fs::create_directories(dir / "empty_textures");
  o.world.textures_dir = (dir / "empty_textures").string();
  EXPECT_THROW(simulateSequence(dir / "seq", o), InputError);
  EXPECT_FALSE(fs::exists(dir / "seq"));
  for (const auto& entry : fs::directory_iterator(dir))
    EXPECT_EQ(entry.path().filename().string().find(".partial"), std::string::npos) << entry.path();
}

TEST(SimulateBadInput, AnEarlierSimulationIsReplacedOnlyWhenTheNewOneIsComplete) {
  const fs::path dir = t::makeTempDir("simulate");
  simulateSequence(dir / "seq", shortRun(1.0));
  SimulationOptions bad = shortRun(1.0);
  bad.world.textures_dir = (dir / "missing_textures").string();
  EXPECT_THROW(simulateSequence(dir / "seq", bad), InputError);
  EXPECT_EQ(io::EurocReader(dir / "seq").frameCount(), 21u) << "the earlier sequence is intact";
  simulateSequence(dir / "seq", shortRun(2.0));
  EXPECT_EQ(io::EurocReader(dir / "seq").frameCount(), 41u);
}

}  // namespace
}  // namespace dlvins::sim
