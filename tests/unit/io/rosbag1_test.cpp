// The ROS 1 bag container against Debian's ROS library itself: bags it writes from the real clip
// are read back by our reader exactly; bags our writer makes are read back by rosbag::View exactly;
// corrupt bags give InputError naming the file.

#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>

#include <gtest/gtest.h>

#include "dlvins/core/error.h"
#include "dlvins/io/bag/bag_reader.h"
#include "support/clip_bag.h"
#include "support/test_paths.h"

namespace dlvins::io::bag {
namespace {
namespace fs = std::filesystem;
using dlvins::testing::ClipBag;
using dlvins::testing::ClipBagOptions;

fs::path clipMav0() { return dlvins::testing::sharedDir() / "data" / "euroc_MH_01_easy_clip" / "mav0"; }

std::vector<std::uint8_t> readAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}
void writeAll(const fs::path& p, const std::vector<std::uint8_t>& bytes) {
  std::ofstream(p, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
}

/// The written messages in the order a bag reader must give them: by time, ties in write order.
std::vector<dlvins::testing::ClipBagMessage> timeOrdered(const ClipBag& bag) {
  auto sorted = bag.messages;
  std::stable_sort(sorted.begin(), sorted.end(), [](const auto& a, const auto& b) { return a.t_ns < b.t_ns; });
  return sorted;
}

std::vector<BagMessage> readAllMessages(BagReader& reader) {
  std::vector<BagMessage> out;
  while (auto m = reader.next()) out.push_back(std::move(*m));
  return out;
}

struct Case {
  std::string compression, images;
};
void PrintTo(const Case& c, std::ostream* os) { *os << c.compression << " chunks, " << c.images << " images"; }

class LibraryWrittenBag : public ::testing::TestWithParam<Case> {};

TEST_P(LibraryWrittenBag, ReadsBackExactlyWhatTheLibraryWrote) {
  DLVINS_REQUIRE_SHARED();
  const auto dir = dlvins::testing::makeTempDir("rosbag1");
  ClipBagOptions options;
  options.compression = GetParam().compression;
  options.images = GetParam().images;
  options.first_frame = 5;
  options.frames = 24;
  options.chunk_bytes = 200 * 1024;  // several chunks, some holding one image
  const ClipBag written = dlvins::testing::writeClipBag(clipMav0(), dir / "clip.bag", options);
  const auto expected = timeOrdered(written);

  auto reader = openBag(written.path);
  EXPECT_EQ(reader->storage(), "rosbag1");
  const auto& topics = reader->topics();
  ASSERT_EQ(topics.size(), 3u);
  const bool raw = options.images == "raw";
  const std::map<std::string, std::pair<std::string, std::string>> types = {
      {options.cam0_topic,
       raw ? std::pair{std::string("sensor_msgs/Image"), std::string(ros::message_traits::md5sum<sensor_msgs::Image>())}
           : std::pair{std::string("sensor_msgs/CompressedImage"),
                       std::string(ros::message_traits::md5sum<sensor_msgs::CompressedImage>())}},
      {options.imu_topic, {"sensor_msgs/Imu", ros::message_traits::md5sum<sensor_msgs::Imu>()}}};
  for (const auto& topic : topics) {
    std::uint64_t count = 0;
    std::int64_t first = -1, last = -1;
    for (const auto& m : written.messages)
      if (m.topic == topic.name) {
        if (first < 0 || m.t_ns < first) first = m.t_ns;
        last = std::max(last, m.t_ns);
        ++count;
      }
    EXPECT_EQ(topic.message_count, count) << topic.name;
    EXPECT_EQ(topic.first_ns, first) << topic.name;
    EXPECT_EQ(topic.last_ns, last) << topic.name;
    EXPECT_EQ(topic.serialization, Serialization::ros1);
    const auto& type = types.at(topic.name == options.cam1_topic ? options.cam0_topic : topic.name);
    EXPECT_EQ(topic.type, type.first);
    EXPECT_EQ(topic.md5sum, type.second);
  }
  EXPECT_EQ(topics[reader->topicIndex(options.imu_topic)].definition,
            ros::message_traits::definition<sensor_msgs::Imu>());

  const auto got = readAllMessages(*reader);
  ASSERT_EQ(got.size(), expected.size());
  std::map<std::string, std::uint64_t> per_topic;
  for (std::size_t i = 0; i < got.size(); ++i) {
    ASSERT_EQ(topics[got[i].topic].name, expected[i].topic) << "message " << i;
    ASSERT_EQ(got[i].receive_ns, expected[i].t_ns) << "message " << i;
    ASSERT_EQ(got[i].data, expected[i].bytes) << "message " << i;
    EXPECT_EQ(got[i].index, per_topic[expected[i].topic]++);
  }

  // select(): cam0 only, frames [8, 17) of those written, by time: exactly those, with their indices.
  std::vector<const dlvins::testing::ClipBagMessage*> cam0;
  for (const auto& m : expected)
    if (m.topic == options.cam0_topic) cam0.push_back(&m);
  reader->select({reader->topicIndex(options.cam0_topic)}, cam0[8]->t_ns, cam0[17]->t_ns);
  const auto subset = readAllMessages(*reader);
  ASSERT_EQ(subset.size(), 9u);
  for (std::size_t i = 0; i < subset.size(); ++i) {
    EXPECT_EQ(subset[i].index, 8 + i);
    EXPECT_EQ(subset[i].receive_ns, cam0[8 + i]->t_ns);
    EXPECT_EQ(subset[i].data, cam0[8 + i]->bytes);
  }
  // Everything from the middle on (no end), every topic.
  const std::int64_t mid = cam0[12]->t_ns;
  reader->select({}, mid, 0);
  const auto tail = readAllMessages(*reader);
  const auto first_tail = std::find_if(expected.begin(), expected.end(), [&](const auto& m) { return m.t_ns >= mid; });
  ASSERT_EQ(tail.size(), std::size_t(expected.end() - first_tail));
  for (std::size_t i = 0; i < tail.size(); ++i) {
    EXPECT_EQ(tail[i].data, first_tail[std::ptrdiff_t(i)].bytes);
    EXPECT_EQ(tail[i].index, got[std::size_t(first_tail - expected.begin()) + i].index);
  }
}

INSTANTIATE_TEST_SUITE_P(Clip, LibraryWrittenBag,
                         ::testing::Values(Case{"none", "raw"}, Case{"lz4", "raw"}, Case{"bz2", "raw"},
                                           Case{"none", "png"}, Case{"lz4", "jpeg"}, Case{"bz2", "png"}),
                         [](const auto& p) { return p.param.compression + "_" + p.param.images; });

TEST(Rosbag1, SelectSeeksPastWhatLiesBefore) {
  // A bag whose first chunks are corrupt: reading from the start fails, a selection that starts
  // after them never touches them (the index takes it there).
  DLVINS_REQUIRE_SHARED();
  const auto dir = dlvins::testing::makeTempDir("rosbag1");
  ClipBagOptions options;
  options.compression = "lz4";
  options.frames = 20;
  options.chunk_bytes = 64 * 1024;  // about one image per chunk
  const ClipBag written = dlvins::testing::writeClipBag(clipMav0(), dir / "clip.bag", options);
  auto bytes = readAll(written.path);
  // The first chunk's lz4 data: just after the first "compression=lz4" header of a chunk record.
  const std::string tag = "compression=lz4";
  const auto at = std::search(bytes.begin(), bytes.end(), tag.begin(), tag.end());
  ASSERT_NE(at, bytes.end());
  const std::size_t data = std::size_t(at - bytes.begin()) + 200;  // past the rest of the header, into the data
  for (std::size_t i = 0; i < 64; ++i) bytes[data + i] ^= 0x5a;
  writeAll(dir / "corrupt.bag", bytes);

  auto reader = openBag(dir / "corrupt.bag");
  EXPECT_THROW(readAllMessages(*reader), InputError);
  const auto expected = timeOrdered(written);
  // After the error, reading goes on with the chunks after the corrupt one, indices unchanged.
  std::map<std::pair<std::string, std::int64_t>, std::pair<std::uint64_t, const std::vector<std::uint8_t>*>> truth;
  std::map<std::string, std::uint64_t> counts;
  for (const auto& m : expected) truth[{m.topic, m.t_ns}] = {counts[m.topic]++, &m.bytes};
  const auto rest = readAllMessages(*reader);
  EXPECT_GT(rest.size(), expected.size() / 2);
  for (const auto& m : rest) {
    const auto& [index, want] = truth.at({reader->topics()[m.topic].name, m.receive_ns});
    EXPECT_EQ(m.index, index);
    EXPECT_EQ(m.data, *want);
  }
  std::vector<const dlvins::testing::ClipBagMessage*> cam1;
  for (const auto& m : expected)
    if (m.topic == options.cam1_topic) cam1.push_back(&m);
  reader->select({reader->topicIndex(options.cam1_topic)}, cam1[10]->t_ns, 0);
  const auto got = readAllMessages(*reader);
  ASSERT_EQ(got.size(), 10u);
  for (std::size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i].data, cam1[10 + i]->bytes);
    EXPECT_EQ(got[i].index, 10 + i);
  }
}

TEST(Rosbag1, ChunksOverlappingInTimeComeOutInTimeOrder) {
  // Written out of time order by the ROS library (one topic's whole span, then the other's, then
  // a late burst), in small chunks: they overlap in time, and the reader must merge them.
  const auto dir = dlvins::testing::makeTempDir("rosbag1");
  const fs::path path = dir / "overlap.bag";
  struct Written {
    std::string topic;
    std::int64_t t;
    std::vector<std::uint8_t> bytes;
  };
  std::vector<Written> written;
  {
    rosbag::Bag bag(path.string(), rosbag::bagmode::Write);
    bag.setChunkThreshold(2048);
    const auto put = [&](const std::string& topic, std::int64_t t_ns, double value) {
      sensor_msgs::Imu msg;
      msg.header.stamp.fromNSec(std::uint64_t(t_ns));
      msg.angular_velocity.x = value;
      ros::Time t;
      t.fromNSec(std::uint64_t(t_ns));
      bag.write(topic, t, msg);
      std::vector<std::uint8_t> bytes(ros::serialization::serializationLength(msg));
      ros::serialization::OStream stream(bytes.data(), std::uint32_t(bytes.size()));
      ros::serialization::serialize(stream, msg);
      written.push_back({topic, t_ns, std::move(bytes)});
    };
    for (int i = 0; i < 200; ++i) put("/a", 1000000000 + i * 5000000, i);
    for (int i = 0; i < 100; ++i) put("/b", 1000000000 + i * 10000000, -i);  // same times as /a's even ones
    for (int i = 0; i < 20; ++i) put("/a", 1000000000 + i * 50000000 + 1, 1000 + i);
    bag.close();
  }
  auto expected = written;
  std::stable_sort(expected.begin(), expected.end(), [](const auto& a, const auto& b) { return a.t < b.t; });
  auto reader = openBag(path);
  ASSERT_EQ(reader->topics().size(), 2u);
  EXPECT_EQ(reader->topics()[reader->topicIndex("/a")].message_count, 220u);
  const auto got = readAllMessages(*reader);
  ASSERT_EQ(got.size(), expected.size());
  std::map<std::string, std::uint64_t> per_topic;
  for (std::size_t i = 0; i < got.size(); ++i) {
    ASSERT_EQ(reader->topics()[got[i].topic].name, expected[i].topic) << i;
    ASSERT_EQ(got[i].receive_ns, expected[i].t) << i;
    ASSERT_EQ(got[i].data, expected[i].bytes) << i;
    ASSERT_EQ(got[i].index, per_topic[expected[i].topic]++) << i;
  }
  // From the middle, /b only: the same messages and indices as in the whole read.
  const std::int64_t mid = 1000000000 + 333 * 1000000;
  reader->select({reader->topicIndex("/b")}, mid, mid + 200000000);
  const auto part = readAllMessages(*reader);
  std::vector<const BagMessage*> want;
  for (const auto& m : got)
    if (reader->topics()[m.topic].name == "/b" && m.receive_ns >= mid && m.receive_ns < mid + 200000000)
      want.push_back(&m);
  ASSERT_EQ(part.size(), want.size());
  ASSERT_EQ(part.size(), 20u);
  for (std::size_t i = 0; i < part.size(); ++i) {
    EXPECT_EQ(part[i].index, want[i]->index);
    EXPECT_EQ(part[i].data, want[i]->data);
  }
}

TEST(Rosbag1, TopicIndexListsTheTopicsThatExist) {
  DLVINS_REQUIRE_SHARED();
  const auto dir = dlvins::testing::makeTempDir("rosbag1");
  ClipBagOptions options;
  options.frames = 2;
  const ClipBag written = dlvins::testing::writeClipBag(clipMav0(), dir / "clip.bag", options);
  auto reader = openBag(written.path);
  try {
    reader->topicIndex("/cam2/image_raw");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/cam0/image_raw (sensor_msgs/Image, 2)"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(written.path.string()), std::string::npos) << e.what();
  }
}

/// Serialized sensor_msgs of the clip (through the ROS library), for our writer.
ClipBag clipMessages(const fs::path& dir, std::size_t frames) {
  ClipBagOptions options;
  options.frames = frames;
  return dlvins::testing::writeClipBag(clipMav0(), dir / "reference.bag", options);
}

class OurWriter : public ::testing::TestWithParam<std::string> {};

TEST_P(OurWriter, LibraryAndOurReaderReadBackTheSameBytes) {
  DLVINS_REQUIRE_SHARED();
  const auto dir = dlvins::testing::makeTempDir("rosbag1");
  const ClipBag source = clipMessages(dir, 12);
  BagWriterOptions options;
  options.storage = "rosbag1";
  options.compression = GetParam();
  options.chunk_bytes = 300 * 1024;
  const fs::path path = dir / "ours.bag";
  {
    auto writer = createBag(path, options);
    std::map<std::string, std::size_t> ids;
    ids["/cam0/image_raw"] = writer->addTopic("/cam0/image_raw", "sensor_msgs/Image");
    ids["/cam1/image_raw"] = writer->addTopic("/cam1/image_raw", "sensor_msgs/msg/Image");  // a ROS 2 name
    ids["/imu0"] = writer->addTopic("/imu0", "sensor_msgs/Imu");
    for (const auto& m : source.messages) writer->write(ids.at(m.topic), m.t_ns, m.bytes);
    writer->close();
  }

  // The ROS library: same topics, types, MD5 sums, definitions, times and bytes; objects instantiate.
  // (rosbag::View orders messages of equal time in no documented way: both sides are compared
  // sorted by time, then topic.)
  {
    rosbag::Bag bag(path.string(), rosbag::bagmode::Read);
    rosbag::View view(bag);
    auto expected = source.messages;
    const auto by_time_topic = [](const auto& a, const auto& b) {
      return a.t_ns < b.t_ns || (a.t_ns == b.t_ns && a.topic < b.topic);
    };
    std::stable_sort(expected.begin(), expected.end(), by_time_topic);
    std::vector<dlvins::testing::ClipBagMessage> seen;
    for (const rosbag::MessageInstance& m : view) {
      dlvins::testing::ClipBagMessage s;
      s.topic = m.getTopic();
      s.t_ns = std::int64_t(m.getTime().toNSec());
      s.bytes.resize(m.size());
      ros::serialization::OStream stream(s.bytes.data(), std::uint32_t(s.bytes.size()));
      m.write(stream);
      if (s.topic == "/imu0") {
        EXPECT_EQ(m.getDataType(), "sensor_msgs/Imu");
        EXPECT_EQ(m.getMD5Sum(), ros::message_traits::md5sum<sensor_msgs::Imu>());
        EXPECT_EQ(m.getMessageDefinition(), ros::message_traits::definition<sensor_msgs::Imu>());
        auto imu = m.instantiate<sensor_msgs::Imu>();
        ASSERT_TRUE(imu);
        EXPECT_EQ(std::int64_t(imu->header.stamp.toNSec()), s.t_ns);
      } else {
        EXPECT_EQ(m.getDataType(), "sensor_msgs/Image");
        EXPECT_EQ(m.getMD5Sum(), ros::message_traits::md5sum<sensor_msgs::Image>());
        EXPECT_EQ(m.getMessageDefinition(), ros::message_traits::definition<sensor_msgs::Image>());
        auto image = m.instantiate<sensor_msgs::Image>();
        ASSERT_TRUE(image);
        EXPECT_EQ(image->encoding, "mono8");
        EXPECT_EQ(image->width, 752u);
        EXPECT_EQ(std::int64_t(image->header.stamp.toNSec()), s.t_ns);
      }
      seen.push_back(std::move(s));
    }
    std::stable_sort(seen.begin(), seen.end(), by_time_topic);
    ASSERT_EQ(seen.size(), expected.size());
    for (std::size_t i = 0; i < seen.size(); ++i) {
      ASSERT_EQ(seen[i].topic, expected[i].topic) << i;
      ASSERT_EQ(seen[i].t_ns, expected[i].t_ns) << i;
      ASSERT_EQ(seen[i].bytes, expected[i].bytes) << i;
    }
  }
  // Our reader: the same.
  auto reader = openBag(path);
  const auto got = readAllMessages(*reader);
  const auto expected = timeOrdered(source);
  ASSERT_EQ(got.size(), expected.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    ASSERT_EQ(reader->topics()[got[i].topic].name, expected[i].topic);
    ASSERT_EQ(got[i].data, expected[i].bytes);
  }
}

INSTANTIATE_TEST_SUITE_P(Compressions, OurWriter, ::testing::Values("none", "lz4", "bz2"));

TEST(Rosbag1, WriterRejectsBadOptionsAndTimes) {
  const auto dir = dlvins::testing::makeTempDir("rosbag1");
  BagWriterOptions options;
  options.compression = "zstd";
  EXPECT_THROW(createBag(dir / "a.bag", options), InputError);
  options.compression = "none";
  auto writer = createBag(dir / "b.bag", options);
  const auto t = writer->addTopic("/x", "sensor_msgs/Imu");
  EXPECT_THROW(writer->addTopic("/x", "sensor_msgs/Imu"), InputError);
  EXPECT_THROW(writer->write(t, -5, {1, 2, 3}), InputError);
  EXPECT_THROW(writer->write(7, 5, {1, 2, 3}), InputError);
  EXPECT_THROW(createBag(dir / "no_such_dir" / "c.bag", options), InputError);
}

// ---- bad input -------------------------------------------------------------------------------

/// Records of a bag (top level, and inside uncompressed chunks), to aim the corruptions.
struct Rec {
  std::size_t offset, header_len, data_offset, data_len;
  std::uint8_t op;
};
std::uint32_t u32(const std::vector<std::uint8_t>& b, std::size_t at) {
  std::uint32_t v;
  std::memcpy(&v, b.data() + at, 4);
  return v;
}
std::vector<Rec> walk(const std::vector<std::uint8_t>& b, std::size_t pos, std::size_t end) {
  std::vector<Rec> out;
  while (pos + 8 <= end) {
    Rec r{pos, u32(b, pos), 0, 0, 0};
    r.data_offset = pos + 8 + r.header_len;
    r.data_len = u32(b, pos + 4 + r.header_len);
    const std::string header(b.begin() + std::ptrdiff_t(pos + 4), b.begin() + std::ptrdiff_t(pos + 4 + r.header_len));
    r.op = std::uint8_t(header[header.find("op=") + 3]);
    out.push_back(r);
    pos = r.data_offset + r.data_len;
  }
  return out;
}

class BadBag : public ::testing::Test {
 protected:
  void SetUp() override {
    if (dlvins::testing::sharedDir().empty()) GTEST_SKIP() << "../shared not found";
    dir_ = dlvins::testing::makeTempDir("rosbag1_bad");
    ClipBagOptions options;
    options.frames = 3;
    options.chunk_bytes = 100 * 1024;
    good_ = readAll(dlvins::testing::writeClipBag(clipMav0(), dir_ / "good.bag", options).path);
  }
  /// Opening and reading `bytes` (as file `name`) throws InputError naming it.
  void expectInputError(const std::vector<std::uint8_t>& bytes, const std::string& name, const std::string& says = "") {
    const fs::path path = dir_ / name;
    writeAll(path, bytes);
    try {
      auto reader = openBag(path);
      readAllMessages(*reader);
      ADD_FAILURE() << name << ": no error";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
      if (!says.empty()) {
        EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
      }
    }
  }
  fs::path dir_;
  std::vector<std::uint8_t> good_;
};

TEST_F(BadBag, Truncated) {
  const auto recs = walk(good_, 13, good_.size());
  for (double f : {0.001, 0.1, 0.5, 0.9, 0.97, 0.999}) {
    const std::vector<std::uint8_t> cut(good_.begin(), good_.begin() + std::ptrdiff_t(double(good_.size()) * f));
    expectInputError(cut, "truncated_" + std::to_string(int(f * 1000)) + ".bag");
  }
  // Cut right after the last chunk: the index is missing altogether.
  const auto last_chunk = std::find_if(recs.rbegin(), recs.rend(), [](const Rec& r) { return r.op == 0x05; });
  ASSERT_NE(last_chunk, recs.rend());
  expectInputError({good_.begin(), good_.begin() + std::ptrdiff_t(last_chunk->data_offset + last_chunk->data_len)},
                   "no_index.bag", "truncated");
}

TEST_F(BadBag, BrokenLengthsInsideAChunk) {
  // The places where Debian's rosbag::View segfaults or reads a shortened message silently.
  const auto recs = walk(good_, 13, good_.size());
  const auto chunk = std::find_if(recs.begin(), recs.end(), [](const Rec& r) { return r.op == 0x05; });
  ASSERT_NE(chunk, recs.end());
  const auto inner = walk(good_, chunk->data_offset, chunk->data_offset + chunk->data_len);
  const auto msg = std::find_if(inner.begin(), inner.end(), [](const Rec& r) { return r.op == 0x02; });
  ASSERT_NE(msg, inner.end());
  const std::size_t len_at = msg->data_offset - 4;
  for (std::uint32_t len :
       {0x7fffffffu, 0xffffffffu, std::uint32_t(msg->data_len / 2), std::uint32_t(msg->data_len - 1)}) {
    auto bytes = good_;
    std::memcpy(bytes.data() + len_at, &len, 4);
    expectInputError(bytes, "msg_len_" + std::to_string(len) + ".bag", "offset");
  }
  auto header_len = good_;
  const std::uint32_t huge = 0x7ffffff0u;
  std::memcpy(header_len.data() + msg->offset, &huge, 4);
  expectInputError(header_len, "msg_header_len.bag", "offset");
  auto chunk_len = good_;
  std::memcpy(chunk_len.data() + chunk->data_offset - 4, &huge, 4);
  expectInputError(chunk_len, "chunk_len.bag", "offset");
}

TEST_F(BadBag, BrokenIndexRecords) {
  const auto recs = walk(good_, 13, good_.size());
  const auto index = std::find_if(recs.begin(), recs.end(), [](const Rec& r) { return r.op == 0x04; });
  ASSERT_NE(index, recs.end());
  // Its data: entries of (uint32 sec, uint32 nsec, uint32 offset); break the first entry's time, and
  // its header's count (both make rosbag::View segfault).
  auto time = good_;
  const std::uint32_t bad = 0xffffff00u;
  std::memcpy(time.data() + index->data_offset + 4, &bad, 4);
  expectInputError(time, "index_time.bag");
  auto count = good_;
  const std::string tag = "count=";
  const auto at = std::search(count.begin() + std::ptrdiff_t(index->offset), count.end(), tag.begin(), tag.end());
  std::memcpy(&*(at + 6), &bad, 4);
  expectInputError(count, "index_count.bag");
}

TEST_F(BadBag, FlippedBytesInCompressedChunks) {
  for (const std::string compression : {"lz4", "bz2"}) {
    ClipBagOptions options;
    options.frames = 3;
    options.compression = compression;
    auto bytes = readAll(dlvins::testing::writeClipBag(clipMav0(), dir_ / (compression + ".bag"), options).path);
    const auto recs = walk(bytes, 13, bytes.size());
    const auto chunk = std::find_if(recs.begin(), recs.end(), [](const Rec& r) { return r.op == 0x05; });
    ASSERT_NE(chunk, recs.end());
    for (std::size_t i = 0; i < 16; ++i) bytes[chunk->data_offset + chunk->data_len / 2 + i] ^= 0xa5;
    expectInputError(bytes, compression + "_flipped.bag", "corrupt " + compression + " chunk");
  }
}

TEST_F(BadBag, UnknownCompression) {
  auto bytes = good_;
  const std::string tag = "compression=none";
  const auto at = std::search(bytes.begin(), bytes.end(), tag.begin(), tag.end());
  ASSERT_NE(at, bytes.end());
  std::memcpy(&*(at + 12), "zstd", 4);
  expectInputError(bytes, "unknown_compression.bag", "unknown chunk compression 'zstd'");
}

TEST_F(BadBag, NotABag) {
  expectInputError({'h', 'e', 'l', 'l', 'o', '\n'}, "text.bag", "not a ROS 1 bag");
  const auto png = readAll(clipMav0() / "cam0" / "data" / "1403636584763555584.png");
  expectInputError(png, "png.bag", "not a ROS 1 bag");
  expectInputError({}, "empty.bag", "not a ROS 1 bag");
  std::string v12 = "#ROSBAG V1.2\n";
  expectInputError({v12.begin(), v12.end()}, "v12.bag", "unsupported ROS bag version");
  auto unindexed = good_;
  const std::string tag = "index_pos=";
  const auto at = std::search(unindexed.begin(), unindexed.end(), tag.begin(), tag.end());
  std::fill(at + 10, at + 18, 0);
  expectInputError(unindexed, "unindexed.bag", "no index");
}

TEST_F(BadBag, NoCrashOnAnyByteOfTheStructure) {
  // Every byte of every record header and length field, set to 0xff in turn: the reader either
  // reads the bag or throws InputError (a crash or another exception fails the test).
  std::vector<std::size_t> places;
  for (const Rec& r : walk(good_, 13, good_.size())) {
    for (std::size_t i = r.offset; i < r.data_offset; ++i) places.push_back(i);
    if (r.op == 0x05)
      for (const Rec& q : walk(good_, r.data_offset, r.data_offset + r.data_len))
        for (std::size_t i = q.offset; i < q.data_offset; ++i) places.push_back(i);
    if (r.op == 0x04 || r.op == 0x06 || r.op == 0x07)
      for (std::size_t i = r.data_offset; i < r.data_offset + std::min<std::size_t>(r.data_len, 64); ++i)
        places.push_back(i);
  }
  ASSERT_GT(places.size(), 500u);
  std::size_t errors = 0;
  const fs::path path = dir_ / "mutant.bag";
  for (std::size_t k = 0; k < places.size(); k += 3) {
    auto bytes = good_;
    bytes[places[k]] ^= 0xff;
    writeAll(path, bytes);
    try {
      auto reader = openBag(path);
      readAllMessages(*reader);
    } catch (const InputError& e) {
      ++errors;
      EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
    }
  }
  EXPECT_GT(errors, places.size() / 3 / 2);
}

}  // namespace
}  // namespace dlvins::io::bag
