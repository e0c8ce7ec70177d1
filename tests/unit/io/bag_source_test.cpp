// The bag source (io/bag/bag_source.h) over an in-memory bag: the real clip's frames and IMU
// samples, serialized as ROS 1 or CDR messages that arrive in the order a recorder receives them
// (images a few milliseconds late), must come out exactly as the EuRoC folder reader gives them.
#include <algorithm>
#include <fstream>
#include <functional>
#include <map>

#include <gtest/gtest.h>

#include "dlvins/core/error.h"
#include "dlvins/io/bag/bag_source.h"
#include "dlvins/io/bag/ros_messages.h"
#include "dlvins/io/euroc/euroc_reader.h"
#include "support/test_paths.h"

namespace dlvins::io::bag {
namespace {
namespace fs = std::filesystem;

// A bag held in memory: messages are returned in receive-time order (stable), as a container does.
class MemoryBag final : public BagReader {
 public:
  MemoryBag(std::vector<TopicInfo> topics, std::vector<BagMessage> messages) : topics_(std::move(topics)) {
    std::stable_sort(messages.begin(), messages.end(),
                     [](const BagMessage& a, const BagMessage& b) { return a.receive_ns < b.receive_ns; });
    std::map<std::size_t, std::uint64_t> counts;
    for (auto& m : messages) {
      m.index = counts[m.topic]++;
      auto& t = topics_[m.topic];
      if (t.message_count++ == 0) t.first_ns = m.receive_ns;
      t.last_ns = m.receive_ns;
    }
    all_ = std::move(messages);
    select({}, 0, 0);
  }
  const fs::path& path() const override { return path_; }
  std::string storage() const override { return "rosbag1"; }
  const std::vector<TopicInfo>& topics() const override { return topics_; }
  void select(const std::vector<std::size_t>& topics, Timestamp begin, Timestamp end) override {
    topics_wanted_ = topics;
    begin_ = begin;
    end_ = end;
    next_ = 0;
  }
  std::optional<BagMessage> next() override {
    while (next_ < all_.size()) {
      const BagMessage& m = all_[next_++];
      if (!topics_wanted_.empty() && std::find(topics_wanted_.begin(), topics_wanted_.end(), m.topic) == topics_wanted_.end())
        continue;
      if (m.receive_ns < begin_ || (end_ != 0 && m.receive_ns >= end_)) continue;
      return m;
    }
    return std::nullopt;
  }

 private:
  fs::path path_ = "memory.bag";
  std::vector<TopicInfo> topics_;
  std::vector<BagMessage> all_;
  std::vector<std::size_t> topics_wanted_;
  Timestamp begin_ = 0, end_ = 0;
  std::size_t next_ = 0;
};

fs::path clipMav0() { return testing::sharedDir() / "data/euroc_MH_01_easy_clip/mav0"; }

// The first `frames` frames of the clip and the IMU samples the folder reader emits around them.
std::vector<Measurement> folderStream(int frames, int max_cameras) {
  SourceOptions o;
  o.max_cameras = max_cameras;
  o.end_s = 0.05 * frames - 0.025;
  EurocReader reader(clipMav0(), o);
  std::vector<Measurement> out;
  while (auto m = reader.next()) out.push_back(std::move(*m));
  return out;
}

struct BagSpec {
  Serialization serialization = Serialization::ros1;
  bool compressed = false;
  Timestamp image_delay_ns = 6'000'000;  // images arrive after the IMU samples stamped later
};

// The measurements as bag messages on /cam0/image_raw, /cam1/image_raw, /imu0 (topics 0, 1, 2).
std::unique_ptr<MemoryBag> makeBag(const std::vector<Measurement>& stream, const BagSpec& spec,
                                   const std::function<void(std::vector<BagMessage>&)>& edit = {}) {
  const std::string prefix = spec.serialization == Serialization::cdr ? "sensor_msgs/msg/" : "sensor_msgs/";
  const std::string image_type = prefix + (spec.compressed ? "CompressedImage" : "Image");
  std::vector<TopicInfo> topics(3);
  const std::string names[] = {"/cam0/image_raw", "/cam1/image_raw", "/imu0"};
  for (std::size_t k = 0; k < 3; ++k) {
    topics[k].name = names[k];
    topics[k].type = k < 2 ? image_type : prefix + "Imu";
    topics[k].serialization = spec.serialization;
  }
  std::vector<BagMessage> messages;
  std::uint32_t seq = 0;
  for (const auto& m : stream) {
    if (const auto* s = std::get_if<ImuSample>(&m)) {
      ImuMsg imu;
      imu.header = {seq++, s->t_ns, "imu4"};
      imu.angular_velocity = s->gyr;
      imu.linear_acceleration = s->acc;
      messages.push_back({2, s->t_ns + 500'000, 0, encodeImu(imu, spec.serialization)});
      continue;
    }
    const auto& f = std::get<ImageFrame>(m);
    for (std::size_t c = 0; c < f.images.size(); ++c) {
      const Image8U& image = f.images[c].get();
      std::vector<std::uint8_t> bytes;
      if (spec.compressed) {
        CompressedImageMsg msg;
        msg.header = {seq++, f.t_ns, fmt::format("cam{}", c)};
        msg.format = "png";
        const auto file = f.images[c].path();
        std::ifstream in(file, std::ios::binary);
        msg.data.assign(std::istreambuf_iterator<char>(in), {});
        bytes = encodeCompressedImage(msg, spec.serialization);
      } else {
        bytes = encodeImage(grayToImage(image, f.t_ns, fmt::format("cam{}", c)), spec.serialization);
      }
      messages.push_back({c, f.t_ns + spec.image_delay_ns + static_cast<Timestamp>(c) * 100'000, 0, std::move(bytes)});
    }
  }
  if (edit) edit(messages);
  return std::make_unique<MemoryBag>(std::move(topics), std::move(messages));
}

SourceOptions bagOptions(int max_cameras) {
  SourceOptions o;
  o.max_cameras = max_cameras;
  o.calibration = clipMav0().string();  // the clip's own sensor.yaml files as the calibration folder
  return o;
}

void expectSameStream(const std::vector<Measurement>& want, SensorSource& source, std::size_t compare_pixels) {
  std::size_t i = 0, frames = 0;
  while (auto m = source.next()) {
    ASSERT_LT(i, want.size()) << "more measurements than the folder";
    ASSERT_EQ(m->index(), want[i].index()) << "measurement " << i;
    if (const auto* s = std::get_if<ImuSample>(&*m)) {
      const auto& w = std::get<ImuSample>(want[i]);
      EXPECT_EQ(s->t_ns, w.t_ns);
      EXPECT_EQ(s->gyr, w.gyr);
      EXPECT_EQ(s->acc, w.acc);
    } else {
      const auto& f = std::get<ImageFrame>(*m);
      const auto& w = std::get<ImageFrame>(want[i]);
      EXPECT_EQ(f.t_ns, w.t_ns);
      EXPECT_EQ(f.seq, w.seq);
      ASSERT_EQ(f.images.size(), w.images.size());
      if (frames++ < compare_pixels)
        for (std::size_t c = 0; c < f.images.size(); ++c) {
          EXPECT_EQ(f.images[c].get().width, w.images[c].get().width);
          EXPECT_EQ(f.images[c].get().pixels, w.images[c].get().pixels) << "frame " << f.seq << " cam" << c;
        }
    }
    ++i;
  }
  EXPECT_EQ(i, want.size());
}

TEST(BagSource, Ros1StereoGivesTheFolderStream) {
  DLVINS_REQUIRE_SHARED();
  const auto want = folderStream(40, 0);
  const auto source = makeBagSource(makeBag(want, {}), bagOptions(0));
  EXPECT_EQ(source->rig().cameras.size(), 2u);
  EXPECT_EQ(source->frameCount(), 40u);
  expectSameStream(want, *source, 40);
  const auto* stats = bagSourceStats(*source);
  ASSERT_NE(stats, nullptr);
  EXPECT_EQ(stats->frames, 40u);
  EXPECT_EQ(stats->unpaired, 0u);
  EXPECT_EQ(stats->backwards, 0u);
  EXPECT_EQ(stats->imu_gaps, 0u);
}

TEST(BagSource, CdrMonoAndCompressedGiveTheFolderStream) {
  DLVINS_REQUIRE_SHARED();
  const auto mono = folderStream(30, 1);
  const auto cdr = makeBagSource(makeBag(mono, {Serialization::cdr}), bagOptions(1));
  EXPECT_EQ(cdr->rig().cameras.size(), 1u);
  expectSameStream(mono, *cdr, 30);
  const auto stereo = folderStream(20, 0);
  const auto png = makeBagSource(makeBag(stereo, {Serialization::ros1, true}), bagOptions(0));
  expectSameStream(stereo, *png, 20);
}

TEST(BagSource, PairsByStampCountsUnpairedAndBackwardsAndGaps) {
  DLVINS_REQUIRE_SHARED();
  const auto want = folderStream(30, 0);
  BagSpec spec;
  const auto source = makeBagSource(makeBag(want, spec,
                                            [](std::vector<BagMessage>& m) {
                                              // cam1 of the 5th frame goes missing; IMU samples 100-109 too
                                              int cam1 = 0, imu = 0;
                                              std::vector<BagMessage> kept;
                                              for (auto& x : m) {
                                                if (x.topic == 1 && cam1++ == 4) continue;
                                                if (x.topic == 2 && imu >= 100 && imu < 110) { ++imu; continue; }
                                                if (x.topic == 2) ++imu;
                                                kept.push_back(std::move(x));
                                              }
                                              m = std::move(kept);
                                            }),
                                    bagOptions(0));
  std::vector<Timestamp> frames;
  std::vector<std::size_t> images;
  std::size_t imu = 0;
  while (auto m = source->next()) {
    if (const auto* f = std::get_if<ImageFrame>(&*m)) {
      frames.push_back(f->t_ns);
      images.push_back(f->images.size());
    } else {
      ++imu;
    }
  }
  const auto* stats = bagSourceStats(*source);
  EXPECT_EQ(frames.size(), 30u);
  EXPECT_EQ(stats->unpaired, 1u);  // cam0 of the 5th frame
  EXPECT_EQ(stats->imu_gaps, 1u);
  EXPECT_NEAR(toSeconds(stats->longest_imu_gap_ns), 11 * 0.005, 1e-4);
  EXPECT_TRUE(std::is_sorted(frames.begin(), frames.end()));
  std::vector<Timestamp> cam0;
  for (const auto& m : want)
    if (const auto* f = std::get_if<ImageFrame>(&m)) cam0.push_back(f->t_ns);
  // The frame without its cam1 comes with cam0 alone (the run's faults.stereo_partner decides).
  ASSERT_EQ(frames[4], cam0[4]);
  EXPECT_EQ(images[4], 1u);
  EXPECT_EQ(std::count(images.begin(), images.end(), 2u), 29);
  const auto counters = source->counters();
  EXPECT_EQ(counters.at("unpaired_images"), 1.0);
  EXPECT_EQ(counters.at("imu_gaps"), 1.0);
}

TEST(BagSource, StampsThatGoBackwardsAreSkippedAndCounted) {
  DLVINS_REQUIRE_SHARED();
  const auto want = folderStream(20, 1);
  // The 8th cam0 image carries the 3rd one's header stamp (a replayed message).
  std::vector<Timestamp> cam0;
  for (const auto& m : want)
    if (const auto* f = std::get_if<ImageFrame>(&m)) cam0.push_back(f->t_ns);
  const auto source = makeBagSource(makeBag(want, {},
                                            [&](std::vector<BagMessage>& m) {
                                              int k = 0;
                                              for (auto& x : m)
                                                if (x.topic == 0 && k++ == 7) {
                                                  ImageMsg img = decodeImage(x.data, Serialization::ros1);
                                                  img.header.stamp_ns = cam0[2];
                                                  x.data = encodeImage(img, Serialization::ros1);
                                                }
                                            }),
                                    bagOptions(1));
  std::vector<Timestamp> got;
  while (auto m = source->next())
    if (const auto* f = std::get_if<ImageFrame>(&*m)) got.push_back(f->t_ns);
  EXPECT_EQ(got.size(), cam0.size() - 1);
  EXPECT_TRUE(std::is_sorted(got.begin(), got.end()));
  EXPECT_EQ(std::find(got.begin(), got.end(), cam0[7]), got.end());
  EXPECT_EQ(bagSourceStats(*source)->backwards, 1u);
}

TEST(BagSource, ReceiveStampsTimeOffsetAndWindow) {
  DLVINS_REQUIRE_SHARED();
  const auto want = folderStream(40, 1);
  std::vector<Timestamp> cam0;
  for (const auto& m : want)
    if (const auto* f = std::get_if<ImageFrame>(&m)) cam0.push_back(f->t_ns);
  SourceOptions o = bagOptions(1);
  o.stamp = "receive";
  o.time_offset_ns = -6'000'000;  // the images' transport delay, taken off again
  const auto source = makeBagSource(makeBag(want, {}), o);
  std::vector<Timestamp> got;
  while (auto m = source->next())
    if (const auto* f = std::get_if<ImageFrame>(&*m)) got.push_back(f->t_ns);
  EXPECT_EQ(got, cam0);

  SourceOptions w = bagOptions(1);
  w.start_s = 0.5;
  w.end_s = 1.0;
  const auto windowed = makeBagSource(makeBag(want, {}), w);
  std::vector<Timestamp> in_window;
  while (auto m = windowed->next())
    if (const auto* f = std::get_if<ImageFrame>(&*m)) in_window.push_back(f->t_ns);
  // The window is relative to cam0's first stamp, both ends included, as in the folder reader.
  std::vector<Timestamp> expected;
  for (Timestamp t : cam0)
    if (t >= cam0[0] + 500'000'000 && t <= cam0[0] + 1'000'000'000) expected.push_back(t);
  EXPECT_GE(expected.size(), 10u);
  EXPECT_EQ(in_window, expected);
  SourceOptions folder_window;
  folder_window.max_cameras = 1;
  folder_window.start_s = 0.5;
  folder_window.end_s = 1.0;
  EurocReader folder(clipMav0(), folder_window);
  EXPECT_EQ(folder.frameCount(), expected.size());
  EXPECT_EQ(folder.firstFrameStamp(), expected.front());
}

TEST(BagSource, BadInputNamesTheBagTopicAndMessage) {
  DLVINS_REQUIRE_SHARED();
  const auto want = folderStream(10, 0);
  // Missing calibration.
  EXPECT_THROW(
      {
        try {
          makeBagSource(makeBag(want, {}), SourceOptions{});
        } catch (const InputError& e) {
          EXPECT_EQ(e.where().field, "reader.calibration");
          throw;
        }
      },
      InputError);
  // A topic that does not exist: the error lists those that do.
  SourceOptions o = bagOptions(0);
  o.topics.cam1 = "/right/image_raw";
  try {
    makeBagSource(makeBag(want, {}), o);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().field, "reader.topics.cam1");
    EXPECT_EQ(e.where().file, "memory.bag");
    EXPECT_NE(std::string(e.what()).find("/cam0/image_raw (sensor_msgs/Image"), std::string::npos) << e.what();
  }
  // A topic of the wrong type.
  SourceOptions t = bagOptions(0);
  t.topics.imu = "/cam1/image_raw";
  EXPECT_THROW(makeBagSource(makeBag(want, {}), t), InputError);
  // An unsupported encoding: the error comes when the pixels are asked for, naming topic and index.
  const auto source = makeBagSource(makeBag(want, {},
                                            [](std::vector<BagMessage>& m) {
                                              int k = 0;
                                              for (auto& x : m)
                                                if (x.topic == 0 && k++ == 2) {
                                                  ImageMsg img = decodeImage(x.data, Serialization::ros1);
                                                  img.encoding = "bayer_rggb8";
                                                  x.data = encodeImage(img, Serialization::ros1);
                                                }
                                            }),
                                    bagOptions(0));
  int frame = 0;
  while (auto m = source->next()) {
    const auto* f = std::get_if<ImageFrame>(&*m);
    if (f == nullptr) continue;
    if (frame++ != 2) {
      EXPECT_NO_THROW(f->images[0].get());
      continue;
    }
    try {
      f->images[0].get();
      ADD_FAILURE() << "no error";
    } catch (const InputError& e) {
      EXPECT_EQ(e.where().field, "/cam0/image_raw");
      EXPECT_NE(std::string(e.what()).find("message 2: unsupported image encoding 'bayer_rggb8'"), std::string::npos)
          << e.what();
    }
  }
  // A truncated IMU message: an error naming its index, not a wrong sample.
  const auto corrupt = makeBagSource(makeBag(want, {},
                                             [](std::vector<BagMessage>& m) {
                                               int k = 0;
                                               for (auto& x : m)
                                                 if (x.topic == 2 && k++ == 5) x.data.resize(x.data.size() - 9);
                                             }),
                                     bagOptions(0));
  try {
    while (corrupt->next()) {
    }
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().field, "/imu0");
    EXPECT_NE(std::string(e.what()).find("message 5: sensor_msgs/Imu: truncated"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace dlvins::io::bag
