// Bags through the CLI like a user: a ROS 1 bag written by Debian's ROS library itself and
// rosbag2 bags (MCAP, sqlite3) written by `dlvins convert` give, through `dlvins run`, the very
// odometry of the EuRoC folder they hold (sequential runs, byte for byte); `dlvins convert`
// round-trips bag -> folder -> bag without a changed byte; `dlvins info` lists what is there;
// bad input exits non-zero with an error naming the bag and the topic.
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "dlvins/io/bag/bag_reader.h"
#include "dlvins/io/image_io.h"
#include "dlvins/io/text_table.h"
#include "support/cli_run.h"
#include "support/clip_bag.h"
#include "support/test_paths.h"

namespace dlvins {
namespace {
namespace fs = std::filesystem;
using testing::runDlvins;

fs::path clip() { return testing::sharedDir() / "data/euroc_MH_01_easy_clip"; }

std::string readAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// The first 6 s of the clip (unless `window` says otherwise), stereo, sequential: the reference
// every bag run must reproduce.
std::string runOdometry(const std::string& dataset, const fs::path& out, const std::string& extra = "",
                        const std::string& window = " --set reader.end_s=6") {
  const auto r = runDlvins("run --dataset " + dataset + " --out " + out.string() + " --sequential" + window + extra);
  EXPECT_EQ(r.rc, 0) << r.out;
  return readAll(out / "odometry.tum");
}

const std::string& folderOdometry() {
  static const std::string odometry = [] {
    const fs::path dir = testing::makeTempDir("bag_cli_folder");
    return runOdometry(clip().string(), dir / "run");
  }();
  return odometry;
}

std::string calibration() { return " --set reader.calibration=" + (clip() / "mav0").string(); }

TEST(BagCli, LibraryWrittenRos1BagsGiveTheFolderOdometry) {
  DLVINS_REQUIRE_SHARED();
  const std::string& want = folderOdometry();
  ASSERT_GT(std::count(want.begin(), want.end(), '\n'), 50);
  const fs::path dir = testing::makeTempDir("bag_cli_ros1");
  for (const auto& [compression, images] : {std::pair<std::string, std::string>{"none", "raw"}, {"lz4", "png"}}) {
    SCOPED_TRACE(compression + " " + images);
    testing::ClipBagOptions o;
    o.compression = compression;
    o.images = images;
    o.frames = 130;
    o.keep_bytes = false;
    const fs::path bag = dir / (compression + "_" + images + ".bag");
    testing::writeClipBag(clip() / "mav0", bag, o);
    EXPECT_EQ(runOdometry(bag.string(), dir / ("run_" + compression), calibration()), want);
    const auto summary = nlohmann::json::parse(readAll(dir / ("run_" + compression) / "summary.json"));
    EXPECT_EQ(summary["source"]["name"], "rosbag1");
    EXPECT_EQ(summary["source"]["counters"]["unpaired_images"], 0.0);
    if (compression == "none") {
      // A window (--start / --duration) seeks into the bag: still the folder's odometry.
      const std::string window = " --start 2 --duration 3";
      const std::string folder = runOdometry(clip().string(), dir / "window_folder", "", window);
      EXPECT_GT(std::count(folder.begin(), folder.end(), '\n'), 20);
      EXPECT_EQ(runOdometry(bag.string(), dir / "window_bag", calibration(), window), folder);
      EXPECT_EQ(nlohmann::json::parse(readAll(dir / "window_bag" / "summary.json"))["frames_in"], 61);
    }
    fs::remove(bag);
  }
}

TEST(BagCli, OurRosbag2BagsGiveTheFolderOdometry) {
  DLVINS_REQUIRE_SHARED();
  const std::string& want = folderOdometry();
  const fs::path dir = testing::makeTempDir("bag_cli_ros2");
  for (const auto& [to, compression] : {std::pair<std::string, std::string>{"mcap", "zstd"}, {"sqlite3", "none"}}) {
    SCOPED_TRACE(to);
    const fs::path bag = dir / to;
    const auto c = runDlvins("convert --in " + clip().string() + " --out " + bag.string() + " --to " + to +
                             " --compression " + compression);
    ASSERT_EQ(c.rc, 0) << c.out;
    EXPECT_TRUE(fs::exists(bag / "metadata.yaml"));
    EXPECT_EQ(runOdometry(bag.string(), dir / ("run_" + to), calibration()), want);
    fs::remove_all(bag);
  }
}

std::vector<std::vector<double>> imuRows(const fs::path& csv) {
  const io::TextTable t = io::readTextTable(csv, io::Delimiter::Comma);
  std::vector<std::vector<double>> rows;
  for (const auto& row : t.rows) {
    std::vector<double> v{static_cast<double>(t.nanoseconds(row, 0, "t"))};
    for (std::size_t k = 1; k < 7; ++k) v.push_back(t.number(row, k, "v"));
    rows.push_back(v);
  }
  return rows;
}

TEST(BagCli, ConvertRoundTripsWithoutChangingAByte) {
  DLVINS_REQUIRE_SHARED();
  const fs::path dir = testing::makeTempDir("bag_cli_convert");
  const fs::path bag1 = dir / "one.bag", folder = dir / "folder", bag2 = dir / "two.bag";
  ASSERT_EQ(runDlvins("convert --in " + clip().string() + " --out " + bag1.string() + " --compression lz4").rc, 0);
  const auto back = runDlvins("convert --in " + bag1.string() + " --out " + folder.string() + calibration());
  ASSERT_EQ(back.rc, 0) << back.out;
  ASSERT_EQ(runDlvins("convert --in " + folder.string() + " --out " + bag2.string()).rc, 0);
  // bag -> folder -> bag: the same messages, byte for byte, in the same order.
  const auto a = io::bag::openBag(bag1), b = io::bag::openBag(bag2);
  std::size_t n = 0;
  for (;;) {
    auto ma = a->next(), mb = b->next();
    ASSERT_EQ(ma.has_value(), mb.has_value()) << "message " << n;
    if (!ma) break;
    ASSERT_EQ(a->topics()[ma->topic].name, b->topics()[mb->topic].name) << "message " << n;
    ASSERT_EQ(ma->receive_ns, mb->receive_ns) << "message " << n;
    ASSERT_TRUE(ma->data == mb->data) << "message " << n;
    ++n;
  }
  EXPECT_EQ(n, 400u + 400u + imuRows(clip() / "mav0/imu0/data.csv").size());
  // The folder in between: the clip's pixels and IMU values exactly, its calibration files as they were.
  EXPECT_EQ(imuRows(folder / "mav0/imu0/data.csv"), imuRows(clip() / "mav0/imu0/data.csv"));
  const io::TextTable images = io::readTextTable(clip() / "mav0/cam1/data.csv", io::Delimiter::Comma);
  for (std::size_t k = 0; k < images.rows.size(); k += 37) {
    const auto& row = images.rows[k];
    const fs::path mine = folder / "mav0/cam1/data" / (row.fields[0] + ".png");
    ASSERT_TRUE(fs::exists(mine)) << mine;
    EXPECT_EQ(io::readGrayImage(mine).pixels, io::readGrayImage(clip() / "mav0/cam1/data" / row.fields[1]).pixels);
  }
  EXPECT_EQ(readAll(folder / "mav0/cam0/sensor.yaml"), readAll(clip() / "mav0/cam0/sensor.yaml"));
  fs::remove_all(dir);
}

TEST(BagCli, InfoListsTopicsCountsAndRates) {
  DLVINS_REQUIRE_SHARED();
  const fs::path dir = testing::makeTempDir("bag_cli_info");
  testing::ClipBagOptions o;
  o.frames = 40;
  o.keep_bytes = false;
  const fs::path bag = dir / "clip.bag";
  testing::writeClipBag(clip() / "mav0", bag, o);
  const auto r = runDlvins("info --json " + bag.string());
  ASSERT_EQ(r.rc, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["storage"], "rosbag1");
  std::map<std::string, nlohmann::json> topics;
  for (const auto& t : j["topics"]) topics[t["name"]] = t;
  ASSERT_EQ(topics.size(), 3u);
  EXPECT_EQ(topics["/cam0/image_raw"]["messages"], 40);
  EXPECT_EQ(topics["/cam0/image_raw"]["type"], "sensor_msgs/Image");
  EXPECT_NEAR(topics["/cam0/image_raw"]["rate_hz"].get<double>(), 20.0, 0.05);
  EXPECT_NEAR(topics["/imu0"]["rate_hz"].get<double>(), 200.0, 0.5);
  const auto table = runDlvins("info " + bag.string());
  EXPECT_NE(table.out.find("/cam1/image_raw  sensor_msgs/Image"), std::string::npos) << table.out;
}

TEST(BagCli, BadInputNamesTheBagAndTopic) {
  DLVINS_REQUIRE_SHARED();
  const fs::path dir = testing::makeTempDir("bag_cli_bad");
  testing::ClipBagOptions o;
  o.frames = 20;
  o.keep_bytes = false;
  const fs::path bag = dir / "clip.bag";
  testing::writeClipBag(clip() / "mav0", bag, o);
  // NTU-VIRAL's topics are not in an EuRoC bag: the error says which topics are.
  const auto wrong = runDlvins("run --dataset " + bag.string() + " --out " + (dir / "a").string() +
                               " --dataset-config ntu_viral");
  EXPECT_NE(wrong.rc, 0);
  EXPECT_NE(wrong.out.find(bag.string()), std::string::npos) << wrong.out;
  EXPECT_NE(wrong.out.find("no topic '/right/image_raw'"), std::string::npos) << wrong.out;
  EXPECT_NE(wrong.out.find("/cam0/image_raw (sensor_msgs/Image, 20)"), std::string::npos) << wrong.out;
  // No calibration for a bag: says how to give one.
  const auto uncalibrated = runDlvins("run --dataset " + bag.string() + " --out " + (dir / "b").string());
  EXPECT_NE(uncalibrated.rc, 0);
  EXPECT_NE(uncalibrated.out.find("reader.calibration"), std::string::npos) << uncalibrated.out;
  // A truncated bag: an error naming it, not a crash.
  const std::string bytes = readAll(bag);
  const fs::path cut = dir / "cut.bag";
  std::ofstream(cut, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size() / 2));
  const auto truncated = runDlvins("run --dataset " + cut.string() + " --out " + (dir / "c").string() + calibration());
  EXPECT_NE(truncated.rc, 0);
  EXPECT_LT(truncated.rc, 128) << "crashed: " << truncated.out;
  EXPECT_NE(truncated.out.find(cut.string()), std::string::npos) << truncated.out;
  const auto info = runDlvins("info " + (dir / "missing.bag").string());
  EXPECT_NE(info.rc, 0);
  EXPECT_NE(info.out.find("missing.bag"), std::string::npos) << info.out;
}

}  // namespace
}  // namespace dlvins
