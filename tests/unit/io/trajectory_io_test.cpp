#include "dlvins/io/trajectory_io.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "dlvins/core/error.h"
#include "dlvins/core/so3.h"
#include "support/test_paths.h"

namespace dlvins::io {
namespace {

using ::testing::HasSubstr;
namespace t = dlvins::testing;

/// Expects readTrajectory(path) to throw an InputError whose location is file:line:field.
void expectInputError(const std::filesystem::path& path, int line, const std::string& field,
                      const std::string& message_part, TrajectoryFormat format = TrajectoryFormat::Auto) {
  try {
    readTrajectory(path, format);
    FAIL() << "no error for " << path;
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().file, path.string());
    EXPECT_EQ(e.where().line, line) << e.what();
    EXPECT_EQ(e.where().field, field) << e.what();
    EXPECT_THAT(e.what(), HasSubstr(message_part));
  }
}

Trajectory makeTrajectory(bool with_states) {
  Trajectory traj;
  if (with_states) traj.states.emplace();
  for (int i = 0; i < 5; ++i) {
    traj.stamps.push_back(1403636584763555584LL + i * 5'000'000LL);
    traj.poses.emplace_back(so3::expQuat(Eigen::Vector3d(0.1 * i, -0.2, 0.3 + 0.01 * i)),
                            Eigen::Vector3d(1.0 + i, -2.5 * i, 0.125 + 1e-7 * i));
    if (with_states) {
      traj.states->velocity.emplace_back(0.1 * i, 0.2, -0.3);
      traj.states->gyro_bias.emplace_back(-0.002, 0.02, 0.07);
      traj.states->accel_bias.emplace_back(-0.01, 0.1, 0.09 + i);
    }
  }
  return traj;
}

void expectSamePoses(const Trajectory& a, const Trajectory& b, double tol) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_LT((a.poses[i].translation() - b.poses[i].translation()).norm(), tol);
    EXPECT_LT(so3::angle(a.poses[i].quaternion().conjugate() * b.poses[i].quaternion()), tol);
  }
}

TEST(TrajectoryIo, TumRoundTripKeepsNanosecondStamps) {
  const auto dir = t::makeTempDir("traj");
  const Trajectory traj = makeTrajectory(false);
  writeTrajectory(traj, dir / "a.tum", TrajectoryFormat::Tum);
  EXPECT_EQ(detectTrajectoryFormat(dir / "a.tum"), TrajectoryFormat::Tum);
  const Trajectory back = readTrajectory(dir / "a.tum");
  EXPECT_EQ(back.stamps, traj.stamps);
  expectSamePoses(traj, back, 1e-12);
}

TEST(TrajectoryIo, AslRoundTripWithAndWithoutStates) {
  const auto dir = t::makeTempDir("traj");
  for (const bool states : {false, true}) {
    const Trajectory traj = makeTrajectory(states);
    writeTrajectory(traj, dir / "gt.csv", TrajectoryFormat::Asl);
    EXPECT_EQ(detectTrajectoryFormat(dir / "gt.csv"), TrajectoryFormat::Asl);
    const Trajectory back = readTrajectory(dir / "gt.csv");
    EXPECT_EQ(back.stamps, traj.stamps);
    expectSamePoses(traj, back, 1e-12);
    ASSERT_EQ(back.states.has_value(), states);
    if (states) {
      EXPECT_TRUE(back.states->accel_bias[3].isApprox(traj.states->accel_bias[3]));
      EXPECT_TRUE(back.states->velocity[2].isApprox(traj.states->velocity[2]));
    }
  }
}

TEST(TrajectoryIo, KittiRoundTripUsesIndexStamps) {
  const auto dir = t::makeTempDir("traj");
  const Trajectory traj = makeTrajectory(false);
  writeTrajectory(traj, dir / "poses.txt", TrajectoryFormat::Kitti);
  EXPECT_EQ(detectTrajectoryFormat(dir / "poses.txt"), TrajectoryFormat::Kitti);
  const Trajectory back = readTrajectory(dir / "poses.txt");
  EXPECT_TRUE(back.index_stamps);
  EXPECT_EQ(back.stamps, (std::vector<Timestamp>{0, 1, 2, 3, 4}));
  expectSamePoses(traj, back, 1e-12);
}

TEST(TrajectoryIo, PositionOnlyFilesHaveNoOrientation) {
  const auto dir = t::makeTempDir("traj");
  const auto path = t::writeFile(dir / "a.txyz", "1403636583.513555527 -0.019876 -0.033994 -0.139170\n"
                                                 "1403636583.613555431 -0.021366 -0.030177 -0.205900\n");
  const Trajectory traj = readTrajectory(path);
  EXPECT_FALSE(traj.has_orientation);
  EXPECT_EQ(traj.stamps[1], 1403636583613555431LL);
  EXPECT_DOUBLE_EQ(traj.poses[1].translation().z(), -0.2059);
}

TEST(TrajectoryIo, ReadsTheSharedFilesOfEveryFormat) {
  DLVINS_REQUIRE_SHARED();
  const auto data = t::sharedDir() / "data";
  const Trajectory tum = readTrajectory(data / "euroc_gt_tum/MH_01_easy.txt");
  EXPECT_GT(tum.size(), 30000u);
  const Trajectory asl8 = readTrajectory(data / "euroc_MH_01_easy_clip/mav0/state_groundtruth_estimate0/data.csv");
  EXPECT_FALSE(asl8.states.has_value());
  EXPECT_EQ(asl8.stamps.front(), 1403636583763560000LL);
  EXPECT_NEAR(asl8.poses.front().translation().x(), 4.704289, 1e-12);
  EXPECT_NEAR(asl8.poses.front().quaternion().w(), 0.545651, 1e-5);
  const Trajectory asl17 = readTrajectory(data / "euroc_imu_gt/V1_02_medium/state_groundtruth_estimate0/data.csv");
  ASSERT_TRUE(asl17.states.has_value());
  EXPECT_EQ(asl17.size(), 16702u);
  EXPECT_NEAR(asl17.states->accel_bias.front().y(), 0.103464, 1e-12);
  const Trajectory kitti = readTrajectory(data / "peer_trajectories/evo_testdata/KITTI_00_gt.txt");
  EXPECT_EQ(kitti.size(), 4541u);
  EXPECT_TRUE(kitti.index_stamps);
  const Trajectory txyz = readTrajectory(data / "peer_trajectories/dl_vins_factory_authors/gftt_lk_mono_MH_01_easy_odometry.txyz");
  EXPECT_FALSE(txyz.has_orientation);
  // fr1_xyz has comment lines on top.
  EXPECT_GT(readTrajectory(data / "peer_trajectories/evo_testdata/freiburg1_xyz-groundtruth.txt").size(), 2000u);
}

TEST(TrajectoryIo, ExplicitFormatOverridesDetection) {
  const auto dir = t::makeTempDir("traj");
  // 12 columns are detected as KITTI; read as TUM they are a pose with four extra columns.
  const auto path = t::writeFile(dir / "x.txt", "# header\n1 0 0 0 0 1 0 0 0 0 1 0\n");
  EXPECT_TRUE(readTrajectory(path).index_stamps);
  const Trajectory tum = readTrajectory(path, TrajectoryFormat::Tum);
  EXPECT_FALSE(tum.index_stamps);
  EXPECT_EQ(tum.stamps[0], kNsPerSecond);
  // As t-x-y-z the column count is wrong on line 2.
  expectInputError(path, 2, "", "expected 4 columns", TrajectoryFormat::TumXyz);
  EXPECT_EQ(parseTrajectoryFormat("euroc"), TrajectoryFormat::Asl);
  EXPECT_THROW(parseTrajectoryFormat("bag"), InputError);
}

TEST(TrajectoryIo, TumWithExtraColumnsIgnoresThem) {
  const auto dir = t::makeTempDir("traj");
  // KAIST VIO ground truth: TUM plus 12 covariance columns.
  const auto path = t::writeFile(dir / "k.txt", "# timestamp(s) tx ty tz qx qy qz qw Pr11 Pr12\n"
                                                "1.5 1 2 3 0 0 0 1 0.1 0.2\n2.5 1 2 4 0 0 0 1 0.1 0.2\n");
  const Trajectory traj = readTrajectory(path);
  ASSERT_EQ(traj.size(), 2u);
  EXPECT_DOUBLE_EQ(traj.poses[1].translation().z(), 4.0);
  const auto ragged = t::writeFile(dir / "r.txt", "1.5 1 2 3 0 0 0 1 0.1 0.2\n2.5 1 2 4 0 0 0 1\n");
  expectInputError(ragged, 2, "", "expected 10 columns");
}

TEST(TrajectoryIoBadInput, MissingFile) {
  const auto dir = t::makeTempDir("bad");
  expectInputError(dir / "nope.tum", 0, "", "file not found");
}

TEST(TrajectoryIoBadInput, MalformedNumberNamesLineAndField) {
  const auto dir = t::makeTempDir("bad");
  const auto path = t::writeFile(dir / "a.tum", "# t x y z qx qy qz qw\n"
                                                "1.0 0 0 0 0 0 0 1\n"
                                                "2.0 0 0 abc 0 0 0 1\n");
  expectInputError(path, 3, "tz", "'abc' is not a number");
}

TEST(TrajectoryIoBadInput, WrongColumnCount) {
  const auto dir = t::makeTempDir("bad");
  const auto path = t::writeFile(dir / "a.tum", "1.0 0 0 0 0 0 0 1\n2.0 0 0 0 0 0 1\n");
  expectInputError(path, 2, "", "expected 8 columns");
}

TEST(TrajectoryIoBadInput, UndetectableFormat) {
  const auto dir = t::makeTempDir("bad");
  const auto path = t::writeFile(dir / "a.txt", "1 2 3 4 5 6\n");
  expectInputError(path, 1, "", "cannot detect the trajectory format from 6 columns");
}

TEST(TrajectoryIoBadInput, NonMonotonicTimestamps) {
  const auto dir = t::makeTempDir("bad");
  const auto path = t::writeFile(dir / "a.tum", "1.0 0 0 0 0 0 0 1\n3.0 0 0 0 0 0 0 1\n2.0 0 0 0 0 0 0 1\n");
  expectInputError(path, 3, "timestamp", "non-monotonic timestamp 2.000000000 is earlier than line 2");
}

TEST(TrajectoryIoBadInput, DuplicateTimestampsUnlessAllowed) {
  const auto dir = t::makeTempDir("bad");
  const auto path = t::writeFile(dir / "gt.csv", "#t,x,y,z,qw,qx,qy,qz\n"
                                                 "100,0,0,0,1,0,0,0\n"
                                                 "100,1,0,0,1,0,0,0\n");
  expectInputError(path, 3, "timestamp", "duplicate timestamp");
  const Trajectory kept = readTrajectory(path, TrajectoryReadOptions{TrajectoryFormat::Auto, true, ""});
  EXPECT_EQ(kept.size(), 2u);
}

TEST(TrajectoryIoBadInput, NanValue) {
  const auto dir = t::makeTempDir("bad");
  const auto path = t::writeFile(dir / "a.tum", "1.0 0 0 0 0 0 0 1\n2.0 0 nan 0 0 0 0 1\n");
  expectInputError(path, 2, "ty", "not finite");
  const auto csv = t::writeFile(dir / "gt.csv", "100,0,0,0,1,0,0,0\n200,0,0,0,NaN,0,0,0\n");
  expectInputError(csv, 2, "q_w", "not finite");
}

TEST(TrajectoryIoBadInput, ZeroQuaternion) {
  const auto dir = t::makeTempDir("bad");
  const auto path = t::writeFile(dir / "a.tum", "1.0 0 0 0 0 0 0 0\n");
  expectInputError(path, 1, "qw", "zero norm");
}

TEST(TrajectoryIoBadInput, EmptyFile) {
  const auto dir = t::makeTempDir("bad");
  const auto path = t::writeFile(dir / "a.tum", "# only a comment\n\n");
  expectInputError(path, 0, "", "no poses");
}

TEST(TrajectoryIoBadInput, NonIntegerAslTimestamp) {
  const auto dir = t::makeTempDir("bad");
  const auto path = t::writeFile(dir / "gt.csv", "1.5,0,0,0,1,0,0,0\n");
  expectInputError(path, 1, "timestamp", "not an integer timestamp");
}

TEST(TrajectoryIoBadInput, KittiRotationThatIsNotARotation) {
  const auto dir = t::makeTempDir("bad");
  const auto path = t::writeFile(dir / "k.txt", "1 0 0 0 0 1 0 0 0 0 1 0\n0 0 0 0 0 0 0 0 0 0 0 0\n");
  expectInputError(path, 2, "r11", "not a rotation");
}

TEST(TrajectoryIo, WriterNeverLeavesAHalfWrittenFile) {
  const auto dir = t::makeTempDir("traj");
  const Trajectory traj = makeTrajectory(false);
  writeTrajectory(traj, dir / "out.tum");
  // A directory where the file should go: the write fails with a clear error, nothing else changes.
  std::filesystem::create_directories(dir / "blocked.tum");
  EXPECT_THROW(writeTrajectory(traj, dir / "blocked.tum"), InputError);
  EXPECT_EQ(readTrajectory(dir / "out.tum").size(), traj.size());
  for (const auto& entry : std::filesystem::directory_iterator(dir))
    EXPECT_EQ(entry.path().string().find(".tmp."), std::string::npos) << entry.path();
}

}  // namespace
}  // namespace dlvins::io
