#include "dlvins/io/euroc/euroc_reader.h"

#include <algorithm>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "dlvins/core/error.h"
#include "support/test_paths.h"

namespace dlvins::io {
namespace {

using ::testing::HasSubstr;
namespace t = dlvins::testing;
namespace fs = std::filesystem;

fs::path clip() { return t::sharedDir() / "data/euroc_MH_01_easy_clip"; }

TEST(EurocReader, ReadsTheRealClipInTimeOrder) {
  DLVINS_REQUIRE_SHARED();
  EurocReader reader(clip());
  ASSERT_EQ(reader.cameras().size(), 2u);
  EXPECT_EQ(reader.frameCount(), 400u);
  EXPECT_EQ(reader.unsyncedFrames(), 0u);
  EXPECT_EQ(reader.firstFrameStamp(), 1403636584763555584LL);
  EXPECT_EQ(reader.lastFrameStamp(), 1403636604713555456LL);
  EXPECT_EQ(reader.cameras()[0].model->width(), 752);
  EXPECT_NEAR(reader.imu().noise.accel_noise_density, 2.0e-3, 1e-15);
  EXPECT_NEAR(reader.imu().rate_hz, 200.0, 0.0);

  std::size_t frames = 0, imu = 0;
  Timestamp last = 0;
  Timestamp last_imu = 0;
  bool imu_before_first_frame = false;
  while (auto m = reader.next()) {
    const Timestamp stamp = std::visit([](const auto& x) { return x.t_ns; }, *m);
    EXPECT_GE(stamp, last);
    last = stamp;
    if (const auto* f = std::get_if<ImageFrame>(&*m)) {
      EXPECT_EQ(f->seq, frames);
      ASSERT_EQ(f->images.size(), 2u);
      EXPECT_FALSE(f->images[0].decoded()) << "images are decoded lazily";
      EXPECT_LE(last_imu, f->t_ns);
      if (frames == 0) imu_before_first_frame = imu > 0;
      ++frames;
    } else {
      last_imu = stamp;
      ++imu;
    }
  }
  EXPECT_EQ(frames, 400u);
  EXPECT_TRUE(imu_before_first_frame);
  // Every sample within the frame span plus one on each side.
  std::size_t inside = 0;
  for (const auto& s : reader.imuSamples())
    inside += s.t_ns >= reader.firstFrameStamp() && s.t_ns <= reader.lastFrameStamp();
  EXPECT_EQ(imu, inside + 2u);
  EXPECT_NEAR(static_cast<double>(inside), 19.95 * 200.0, 1.0);
  EXPECT_GE(last_imu, reader.lastFrameStamp());
}

TEST(EurocReader, DecodesImagesOnDemand) {
  DLVINS_REQUIRE_SHARED();
  EurocReader reader(clip(), {.end_s = 0.2});
  std::optional<ImageFrame> frame;
  while (auto m = reader.next())
    if (auto* f = std::get_if<ImageFrame>(&*m)) {
      frame = *f;
      break;
    }
  ASSERT_TRUE(frame.has_value());
  const Image8U& left = frame->images[0].get();
  EXPECT_EQ(left.width, 752);
  EXPECT_EQ(left.height, 480);
  EXPECT_EQ(left.channels, 1);
  EXPECT_TRUE(frame->images[0].decoded());
  // A textured machine hall, not a blank image.
  double mean = 0.0;
  for (const auto v : left.pixels) mean += v;
  mean /= static_cast<double>(left.pixels.size());
  EXPECT_GT(mean, 10.0);
  EXPECT_LT(mean, 245.0);
}

TEST(EurocReader, StartEndStrideAndMono) {
  DLVINS_REQUIRE_SHARED();
  EurocReader reader(clip(), {.start_s = 0.99, .end_s = 3.01, .stride = 2, .max_cameras = 1});
  EXPECT_EQ(reader.cameras().size(), 1u);
  // Frames 20..60 (1.0 .. 3.0 s after the first one at 20 Hz), every second one.
  EXPECT_EQ(reader.frameCount(), 21u);
  EXPECT_NEAR(toSeconds(reader.firstFrameStamp() - 1403636584763555584LL), 1.0, 0.026);
  std::size_t frames = 0;
  while (auto m = reader.next()) {
    if (const auto* f = std::get_if<ImageFrame>(&*m)) {
      EXPECT_EQ(f->images.size(), 1u);
      ++frames;
    }
  }
  EXPECT_EQ(frames, 21u);
  reader.rewind();
  EXPECT_TRUE(reader.next().has_value());
}

TEST(EurocReader, GroundTruthOfTheClip) {
  DLVINS_REQUIRE_SHARED();
  EurocReader reader(clip());
  const auto gt = reader.groundTruth();
  ASSERT_TRUE(gt.has_value());
  EXPECT_FALSE(gt->states.has_value()) << "the clip's ground truth has 8 columns";
  EXPECT_LE(gt->stamps.front(), reader.firstFrameStamp());
  EXPECT_GE(gt->stamps.back(), reader.lastFrameStamp());
}

/// Copies the clip's calibration and the first `n` frames into a small writable dataset.
fs::path makeSmallDataset(const std::string& tag, int n) {
  const fs::path dir = t::makeTempDir(tag) / "mav0";
  const fs::path src = clip() / "mav0";
  for (const char* cam : {"cam0", "cam1"}) {
    fs::create_directories(dir / cam / "data");
    fs::copy_file(src / cam / "sensor.yaml", dir / cam / "sensor.yaml");
    std::ifstream in(src / cam / "data.csv");
    std::ofstream out(dir / cam / "data.csv");
    std::string line;
    std::getline(in, line);
    out << line << "\n";
    for (int i = 0; i < n && std::getline(in, line); ++i) {
      out << line << "\n";
      const std::string file = line.substr(line.find(',') + 1);
      fs::copy_file(src / cam / "data" / file, dir / cam / "data" / file);
    }
  }
  fs::create_directories(dir / "imu0");
  fs::copy_file(src / "imu0/sensor.yaml", dir / "imu0/sensor.yaml");
  fs::copy_file(src / "imu0/data.csv", dir / "imu0/data.csv");
  return dir;
}

void expectError(const fs::path& dataset, const std::string& file_part, int line, const std::string& field,
                 const std::string& message) {
  try {
    EurocReader reader(dataset);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_THAT(e.where().file, HasSubstr(file_part)) << e.what();
    EXPECT_EQ(e.where().line, line) << e.what();
    EXPECT_EQ(e.where().field, field) << e.what();
    EXPECT_THAT(e.what(), HasSubstr(message));
  }
}

TEST(EurocReaderBadInput, MissingFolder) {
  const auto dir = t::makeTempDir("euroc");
  expectError(dir / "nope", "nope", 0, "", "dataset folder not found");
  expectError(dir, dir.string(), 0, "", "no mav0/cam0 folder");
}

TEST(EurocReaderBadInput, MalformedImuLine) {
  DLVINS_REQUIRE_SHARED();
  const fs::path mav0 = makeSmallDataset("euroc", 3);
  {
    std::ofstream out(mav0 / "imu0/data.csv", std::ios::app);
    out << "1403636604813555456,0.1,0.2,x,0,0,9.8\n";
  }
  expectError(mav0.parent_path(), "imu0/data.csv", 4392, "w_RS_S_z", "'x' is not a number");
}

TEST(EurocReaderBadInput, MissingImageFile) {
  DLVINS_REQUIRE_SHARED();
  const fs::path mav0 = makeSmallDataset("euroc", 3);
  fs::remove(mav0 / "cam1/data/1403636584813555456.png");
  expectError(mav0, "cam1/data.csv", 3, "filename", "does not exist");
}

TEST(EurocReaderBadInput, NonMonotonicImageStamps) {
  DLVINS_REQUIRE_SHARED();
  const fs::path mav0 = makeSmallDataset("euroc", 3);
  std::ofstream(mav0 / "cam0/data.csv", std::ios::app) << "1403636584763555584,1403636584763555584.png\n";
  expectError(mav0, "cam0/data.csv", 5, "timestamp", "non-monotonic");
}

TEST(EurocReaderBadInput, BrokenSensorYaml) {
  DLVINS_REQUIRE_SHARED();
  const fs::path mav0 = makeSmallDataset("euroc", 3);
  std::ofstream(mav0 / "imu0/sensor.yaml") << "T_BS:\n  rows: 4\n  cols: 4\n  data: [1, 0, 0]\nrate_hz: 200\n";
  expectError(mav0, "imu0/sensor.yaml", 4, "T_BS.data", "expected 16 numbers, found 3");
}

// The IMU's noise must come from the data (issue 21: it silently defaulted), or from a calibration
// folder given on purpose.
TEST(EurocReaderBadInput, MissingImuSensorYamlIsAnErrorUnlessACalibrationIsNamed) {
  DLVINS_REQUIRE_SHARED();
  const fs::path mav0 = makeSmallDataset("euroc", 3);
  fs::remove(mav0 / "imu0/sensor.yaml");
  expectError(mav0, "imu0/sensor.yaml", 0, "", "IMU calibration not found");
  SourceOptions o;
  o.calibration = (clip() / "mav0").string();
  EurocReader reader(mav0, o);
  EXPECT_EQ(reader.imu().noise.gyro_noise_density, EurocReader(clip()).imu().noise.gyro_noise_density);
}

TEST(EurocReaderBadInput, InvalidOptions) {
  DLVINS_REQUIRE_SHARED();
  EXPECT_THROW(EurocReader(clip(), {.stride = 0}), InputError);
  EXPECT_THROW(EurocReader(clip(), {.start_s = 2.0, .end_s = 1.0}), InputError);
  try {
    EurocReader reader(clip(), {.start_s = 100.0});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("no image frames"));
  }
}

// A cam0 frame whose cam1 image is missing comes with cam0 alone and is counted (issue 21: such
// frames were dropped without a word); the IMU comes in the file's order (the run's guard judges it).
TEST(EurocReader, AFrameWithoutItsStereoPartnerComesWithCam0AloneAndTheImuInFileOrder) {
  DLVINS_REQUIRE_SHARED();
  const fs::path mav0 = makeSmallDataset("euroc_partner", 4);
  {
    std::ifstream in(mav0 / "cam1/data.csv");
    std::vector<std::string> lines;
    for (std::string line; std::getline(in, line);) lines.push_back(line);
    in.close();
    std::ofstream out(mav0 / "cam1/data.csv");
    for (std::size_t i = 0; i + 1 < lines.size(); ++i) out << lines[i] << "\n";  // the last frame's cam1 gone
  }
  std::vector<ImuSample> imu = readEurocImuCsv(mav0 / "imu0/data.csv");
  const Timestamp first_frame = readEurocImageList(mav0 / "cam0").stamps.front();
  const auto k = static_cast<std::size_t>(
      std::find_if(imu.begin(), imu.end(), [&](const ImuSample& s) { return s.t_ns > first_frame; }) - imu.begin());
  std::swap(imu[k + 1], imu[k + 2]);  // two samples between the first frames
  writeEurocImuCsv(imu, mav0 / "imu0/data.csv");
  EXPECT_THROW(readEurocImuCsv(mav0 / "imu0/data.csv"), InputError);  // a strict reader refuses it
  EurocReader reader(mav0);
  EXPECT_EQ(reader.frameCount(), 4u);
  EXPECT_EQ(reader.unsyncedFrames(), 1u);
  std::vector<std::size_t> images;
  std::vector<Timestamp> stamps;
  while (auto m = reader.next()) {
    if (const auto* f = std::get_if<ImageFrame>(&*m)) images.push_back(f->images.size());
    else stamps.push_back(std::get<ImuSample>(*m).t_ns);
  }
  EXPECT_EQ(images, (std::vector<std::size_t>{2, 2, 2, 1}));
  EXPECT_FALSE(std::is_sorted(stamps.begin(), stamps.end())) << "the swapped samples come as the file has them";
}

}  // namespace
}  // namespace dlvins::io
