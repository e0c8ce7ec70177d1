// rosbag2 containers: the real rosbag2-written samples (sqlite3 and MCAP) read back what their
// metadata.yaml says; our writer's bags (sqlite3, MCAP none/lz4/zstd, split) read back byte for
// byte, in time order, with select() by time and topic; bad input gives InputError.
#include <algorithm>
#include <cstring>
#include <fstream>
#include <map>
#include <random>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include "dlvins/core/error.h"
#include "dlvins/io/bag/bag_reader.h"
#include "support/test_paths.h"

namespace dlvins::io::bag {
namespace {
namespace fs = std::filesystem;

fs::path samples() { return testing::sharedDir() / "data" / "bag_format_samples"; }

std::vector<BagMessage> readAll(BagReader& r) {
  std::vector<BagMessage> out;
  while (auto m = r.next()) out.push_back(std::move(*m));
  return out;
}

/// A CDR string (u32 length with the NUL, aligned to 4 from the end of the 4-byte encapsulation header).
std::string cdrString(const std::vector<std::uint8_t>& d, std::size_t& pos) {
  pos = 4 + ((pos - 4 + 3) & ~std::size_t{3});
  if (pos + 4 > d.size()) throw std::runtime_error("cdr string length past the end");
  std::uint32_t n;
  std::memcpy(&n, d.data() + pos, 4);
  pos += 4;
  if (n == 0 || pos + n > d.size() || d[pos + n - 1] != 0) throw std::runtime_error("bad cdr string");
  std::string s(reinterpret_cast<const char*>(d.data() + pos), n - 1);
  pos += n;
  return s;
}

std::vector<std::uint8_t> fileBytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}
void putBytes(const fs::path& p, const std::vector<std::uint8_t>& b) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

struct SampleCase {
  const char* folder;
  const char* storage;
};

class RealSample : public ::testing::TestWithParam<SampleCase> {};

TEST_P(RealSample, ReadsWhatItsMetadataSays) {
  DLVINS_REQUIRE_SHARED();
  const fs::path bag = samples() / GetParam().folder;
  const YAML::Node info = YAML::LoadFile((bag / "metadata.yaml").string())["rosbag2_bagfile_information"];
  auto reader = openBag(bag);
  EXPECT_EQ(reader->storage(), GetParam().storage);
  const auto& topics = reader->topics();
  ASSERT_EQ(topics.size(), info["topics_with_message_count"].size());
  Timestamp first = std::numeric_limits<Timestamp>::max(), last = 0;
  for (const auto& t : info["topics_with_message_count"]) {
    const auto& tm = t["topic_metadata"];
    const TopicInfo& ours = topics[reader->topicIndex(tm["name"].as<std::string>())];
    EXPECT_EQ(ours.type, tm["type"].as<std::string>());
    EXPECT_EQ(ours.serialization, Serialization::cdr);
    EXPECT_EQ(ours.message_count, t["message_count"].as<std::uint64_t>()) << ours.name;
    if (ours.message_count) {
      first = std::min(first, ours.first_ns);
      last = std::max(last, ours.last_ns);
    }
  }
  EXPECT_EQ(first, info["starting_time"]["nanoseconds_since_epoch"].as<Timestamp>());
  EXPECT_EQ(last - first, info["duration"]["nanoseconds"].as<Timestamp>());

  const auto all = readAll(*reader);
  EXPECT_EQ(all.size(), info["message_count"].as<std::size_t>());
  std::vector<std::uint64_t> seen(topics.size(), 0);
  for (std::size_t i = 0; i < all.size(); ++i) {
    if (i) {
      EXPECT_LE(all[i - 1].receive_ns, all[i].receive_ns);
    }
    EXPECT_EQ(all[i].index, seen[all[i].topic]++);
    ASSERT_GE(all[i].data.size(), 4u);
    EXPECT_EQ(all[i].data[1], 1) << "CDR_LE encapsulation";
  }
  for (std::size_t t = 0; t < topics.size(); ++t) EXPECT_EQ(seen[t], topics[t].message_count);
}

INSTANTIATE_TEST_SUITE_P(Samples, RealSample,
                         ::testing::Values(SampleCase{"rosbag2_py/test/resources/sqlite3/talker", "rosbag2/sqlite3"},
                                           SampleCase{"rosbag2_py/test/resources/mcap/talker", "rosbag2/mcap"},
                                           SampleCase{"rosbag2_tests/resources/sqlite3/cdr_test", "rosbag2/sqlite3"},
                                           SampleCase{"rosbag2_tests/resources/mcap/cdr_test", "rosbag2/mcap"}));

TEST(Rosbag2Samples, TalkerStringsDecode) {
  DLVINS_REQUIRE_SHARED();
  for (const char* storage : {"sqlite3", "mcap"}) {
    auto reader = openBag(samples() / "rosbag2_py/test/resources" / storage / "talker");
    const std::size_t topic = reader->topicIndex("/topic"), rosout = reader->topicIndex("/rosout");
    int n = 0, logs = 0;
    while (auto m = reader->next()) {
      if (m->topic == topic) {
        std::size_t pos = 4;
        EXPECT_EQ(cdrString(m->data, pos), fmt::format("Hello, world! {}", n)) << storage;
        EXPECT_EQ(m->index, static_cast<std::uint64_t>(n));
        ++n;
      } else if (m->topic == rosout) {
        // rcl_interfaces/Log: stamp (8), level (1), name, msg, file, function, line.
        std::size_t pos = 4 + 9;
        EXPECT_EQ(cdrString(m->data, pos), "minimal_publisher");
        EXPECT_EQ(cdrString(m->data, pos), fmt::format("Publishing: 'Hello, world! {}'", logs)) << storage;
        ++logs;
      }
    }
    EXPECT_EQ(n, 10) << storage;
    EXPECT_EQ(logs, 10) << storage;
  }
}

TEST(Rosbag2Samples, SqliteAndMcapHoldTheSameMessages) {
  DLVINS_REQUIRE_SHARED();
  for (const char* bag : {"rosbag2_py/test/resources/{}/talker", "rosbag2_tests/resources/{}/cdr_test"}) {
    auto a = openBag(samples() / fmt::format(fmt::runtime(bag), "sqlite3"));
    auto b = openBag(samples() / fmt::format(fmt::runtime(bag), "mcap"));
    const auto ma = readAll(*a), mb = readAll(*b);
    ASSERT_EQ(ma.size(), mb.size()) << bag;
    for (std::size_t i = 0; i < ma.size(); ++i) {
      EXPECT_EQ(a->topics()[ma[i].topic].name, b->topics()[mb[i].topic].name);
      EXPECT_EQ(ma[i].receive_ns, mb[i].receive_ns);
      EXPECT_EQ(ma[i].index, mb[i].index);
      EXPECT_EQ(ma[i].data, mb[i].data) << bag << " message " << i;
    }
  }
}

TEST(Rosbag2Samples, SingleStorageFilesAndDefinitions) {
  DLVINS_REQUIRE_SHARED();
  auto folder = openBag(samples() / "rosbag2_py/test/resources/mcap/talker");
  for (const char* file : {"rosbag2_py/test/resources/sqlite3/talker/talker.db3",
                           "rosbag2_py/test/resources/mcap/talker/talker.mcap"}) {
    auto r = openBag(samples() / file);
    for (const auto& t : folder->topics()) {
      const auto& o = r->topics()[r->topicIndex(t.name)];
      EXPECT_EQ(o.type, t.type);
      EXPECT_EQ(o.message_count, t.message_count);
      EXPECT_EQ(o.first_ns, t.first_ns);
      EXPECT_EQ(o.last_ns, t.last_ns);
    }
    EXPECT_EQ(readAll(*r).size(), 20u);
  }
  // Both storages keep the message definitions (MCAP schemas, sqlite's message_definitions).
  EXPECT_NE(folder->topics()[folder->topicIndex("/topic")].definition.find("string data"), std::string::npos);
}

TEST(Rosbag2Samples, SelectSeeksByTimeAndKeepsTheWholeBagIndex) {
  DLVINS_REQUIRE_SHARED();
  for (const char* storage : {"sqlite3", "mcap"}) {
    auto r = openBag(samples() / "rosbag2_py/test/resources" / storage / "talker");
    const auto all = readAll(*r);
    const std::size_t topic = r->topicIndex("/topic");
    const Timestamp begin = all[7].receive_ns, end = all[15].receive_ns;
    std::vector<BagMessage> expected;
    for (const auto& m : all)
      if (m.topic == topic && m.receive_ns >= begin && m.receive_ns < end) expected.push_back(m);
    ASSERT_FALSE(expected.empty());
    r->select({topic}, begin, end);
    const auto got = readAll(*r);
    ASSERT_EQ(got.size(), expected.size()) << storage;
    for (std::size_t i = 0; i < got.size(); ++i) {
      EXPECT_EQ(got[i].index, expected[i].index);
      EXPECT_EQ(got[i].data, expected[i].data);
    }
    EXPECT_EQ(got.front().index, 3u) << "the 4th /topic message (index in the whole bag)";
  }
}

// ---- our writer ----

struct Written {
  std::size_t topic;
  Timestamp t;
  std::vector<std::uint8_t> data;
};

/// Three topics written as a recorder would: in arrival order, the IMU's receive times running a
/// little behind the images' (so that neither the files nor the chunks are in time order).
std::vector<Written> makeMessages(int frames) {
  std::mt19937 rng(7);
  std::vector<Written> out;
  const Timestamp t0 = 1403636579763555584;
  for (Timestamp i = 0; i < frames; ++i) {
    for (std::size_t cam = 0; cam < 2; ++cam) {
      std::vector<std::uint8_t> d(20000 + rng() % 5000);
      for (auto& b : d) b = static_cast<std::uint8_t>(rng());
      d[0] = 0, d[1] = 1, d[2] = 0, d[3] = 0;
      out.push_back({cam, t0 + i * 50'000'000, std::move(d)});
    }
    for (Timestamp k = 0; k < 10; ++k) {
      std::vector<std::uint8_t> d(300);
      for (auto& b : d) b = static_cast<std::uint8_t>(rng());
      out.push_back({2, t0 + i * 50'000'000 + k * 5'000'000 - 30'000'000, std::move(d)});
    }
  }
  return out;
}

std::vector<Written> inTimeOrder(std::vector<Written> w) {
  std::stable_sort(w.begin(), w.end(), [](const Written& a, const Written& b) { return a.t < b.t; });
  return w;
}

fs::path writeBag(const fs::path& dir, const BagWriterOptions& o, const std::vector<Written>& msgs) {
  auto w = createBag(dir, o);
  EXPECT_EQ(w->addTopic("/cam0/image_raw", "sensor_msgs/msg/Image", "std_msgs/Header header\nuint32 height\n"), 0u);
  EXPECT_EQ(w->addTopic("/cam1/image_raw", "sensor_msgs/msg/Image"), 1u);
  EXPECT_EQ(w->addTopic("/imu0", "sensor_msgs/msg/Imu"), 2u);
  w->addTopic("/empty", "std_msgs/msg/String");
  for (const auto& m : msgs) w->write(m.topic, m.t, m.data);
  w->close();
  return dir;
}

struct WriterCase {
  const char* storage;
  const char* compression;
};

class Rosbag2Writer : public ::testing::TestWithParam<WriterCase> {};

TEST_P(Rosbag2Writer, ReadsBackByteIdenticalInTimeOrderAcrossSplitFiles) {
  const auto msgs = makeMessages(60);
  BagWriterOptions o;
  o.storage = GetParam().storage;
  o.compression = GetParam().compression;
  o.chunk_bytes = 64 * 1024;
  o.split_bytes = 1'000'000;
  const fs::path dir = writeBag(testing::makeTempDir("rosbag2_writer") / "bag", o, msgs);

  // metadata.yaml as rosbag2 writes it, read independently.
  const YAML::Node info = YAML::LoadFile((dir / "metadata.yaml").string())["rosbag2_bagfile_information"];
  EXPECT_EQ(info["version"].as<int>(), 8);
  const auto files = info["relative_file_paths"].as<std::vector<std::string>>();
  EXPECT_GE(files.size(), 3u);
  for (const auto& f : files) EXPECT_TRUE(fs::is_regular_file(dir / f)) << f;
  EXPECT_EQ(info["message_count"].as<std::size_t>(), msgs.size());
  EXPECT_EQ(info["topics_with_message_count"][2]["message_count"].as<int>(), 600);
  EXPECT_EQ(info["topics_with_message_count"][3]["message_count"].as<int>(), 0);
  EXPECT_EQ(info["files"].size(), files.size());

  const auto expected = inTimeOrder(msgs);
  auto r = openBag(dir);
  EXPECT_EQ(r->storage(), o.storage);
  ASSERT_EQ(r->topics().size(), 4u);
  EXPECT_EQ(r->topics()[0].definition, "std_msgs/Header header\nuint32 height\n");
  EXPECT_EQ(r->topics()[2].message_count, 600u);
  EXPECT_EQ(r->topics()[2].first_ns, expected.front().t);
  EXPECT_EQ(r->topics()[3].message_count, 0u);
  const auto got = readAll(*r);
  ASSERT_EQ(got.size(), expected.size());
  std::vector<std::uint64_t> rank(4, 0);
  for (std::size_t i = 0; i < got.size(); ++i) {
    ASSERT_EQ(got[i].topic, expected[i].topic) << i;
    ASSERT_EQ(got[i].receive_ns, expected[i].t) << i;
    ASSERT_EQ(got[i].index, rank[expected[i].topic]++) << i;
    ASSERT_EQ(got[i].data, expected[i].data) << i;
  }

  // select(): one camera and the IMU over a window well inside the bag, twice (starts over).
  const Timestamp begin = expected[1000].t, end = expected[2500].t;
  for (int pass = 0; pass < 2; ++pass) {
    r->select({2, 1}, begin, end);
    const auto sub = readAll(*r);
    std::vector<std::uint64_t> idx(4, 0);
    std::vector<const Written*> want;
    std::vector<std::uint64_t> want_index;
    for (const auto& m : expected) {
      const std::uint64_t k = idx[m.topic]++;
      if ((m.topic == 1 || m.topic == 2) && m.t >= begin && m.t < end) {
        want.push_back(&m);
        want_index.push_back(k);
      }
    }
    ASSERT_EQ(sub.size(), want.size());
    for (std::size_t i = 0; i < sub.size(); ++i) {
      ASSERT_EQ(sub[i].topic, want[i]->topic);
      ASSERT_EQ(sub[i].receive_ns, want[i]->t);
      ASSERT_EQ(sub[i].index, want_index[i]);
      ASSERT_EQ(sub[i].data, want[i]->data);
    }
  }
  // A window past the end is empty; end 0 means no end.
  r->select({}, expected.back().t + 1, 0);
  EXPECT_FALSE(r->next().has_value());
  r->select({0}, expected.back().t - 200'000'000, 0);
  EXPECT_EQ(readAll(*r).size(), 4u);
}

INSTANTIATE_TEST_SUITE_P(Storages, Rosbag2Writer,
                         ::testing::Values(WriterCase{"rosbag2/sqlite3", "none"}, WriterCase{"rosbag2/mcap", "none"},
                                           WriterCase{"rosbag2/mcap", "lz4"}, WriterCase{"rosbag2/mcap", "zstd"}),
                         [](const auto& p) {
                           return std::string(p.param.storage).substr(8) + "_" + p.param.compression;
                         });

TEST(Rosbag2Writer, McapWithoutSummaryIsScannedLinearly) {
  const auto msgs = makeMessages(20);
  BagWriterOptions o;
  o.storage = "rosbag2/mcap";
  o.compression = "zstd";
  o.chunk_bytes = 50 * 1024;
  const fs::path dir = writeBag(testing::makeTempDir("rosbag2_nosummary") / "bag", o, msgs);
  const fs::path file = dir / "bag_0.mcap";
  auto bytes = fileBytes(file);
  // Footer: summary start, summary offset start, summary CRC, all 0 = no summary.
  std::fill(bytes.end() - 8 - 20, bytes.end() - 8, 0);
  putBytes(file, bytes);
  auto r = openBag(file);
  const auto expected = inTimeOrder(msgs);
  const auto got = readAll(*r);
  ASSERT_EQ(got.size(), expected.size());
  for (std::size_t i = 0; i < got.size(); ++i) ASSERT_EQ(got[i].data, expected[i].data) << i;
  EXPECT_EQ(r->topics()[r->topicIndex("/imu0")].message_count, 200u);
}

TEST(Rosbag2Writer, RejectsWhatItCannotWrite) {
  const fs::path tmp = testing::makeTempDir("rosbag2_reject");
  BagWriterOptions o;
  o.storage = "rosbag2/sqlite3";
  o.compression = "zstd";
  EXPECT_THROW(createBag(tmp / "a", o), InputError);
  o.storage = "rosbag2/mcap";
  o.compression = "bz2";
  EXPECT_THROW(createBag(tmp / "b", o), InputError);
  testing::writeFile(tmp / "c" / "x", "x");
  o.compression = "none";
  EXPECT_THROW(createBag(tmp / "c", o), InputError) << "folder not empty";
}

// ---- bad input ----

/// Runs `f`; expects an InputError whose text holds every one of `parts`.
template <class F>
void expectInputError(F&& f, std::vector<std::string> parts) {
  try {
    f();
    ADD_FAILURE() << "no InputError; expected one with: " << parts.front();
  } catch (const InputError& e) {
    for (const auto& p : parts) EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what() << " / " << p;
  }
}

void drain(const fs::path& p) {
  auto r = openBag(p);
  while (r->next()) {
  }
}

fs::path smallBag(const std::string& tag, const char* storage, const char* compression) {
  BagWriterOptions o;
  o.storage = storage;
  o.compression = compression;
  o.chunk_bytes = 40 * 1024;
  return writeBag(testing::makeTempDir(tag) / "bag", o, makeMessages(8));
}

TEST(Rosbag2BadInput, TruncatedFiles) {
  const fs::path mcap = smallBag("rosbag2_trunc_mcap", "rosbag2/mcap", "zstd") / "bag_0.mcap";
  const auto full = fileBytes(mcap);
  for (std::size_t keep : {full.size() - 1, full.size() / 2, std::size_t{30}, std::size_t{3}}) {
    putBytes(mcap, std::vector<std::uint8_t>(full.begin(), full.begin() + static_cast<std::ptrdiff_t>(keep)));
    expectInputError([&] { drain(mcap); }, {mcap.string()});
    expectInputError([&] { drain(mcap.parent_path()); }, {mcap.string()});
  }
  const fs::path db = smallBag("rosbag2_trunc_db3", "rosbag2/sqlite3", "none") / "bag_0.db3";
  const auto db_full = fileBytes(db);
  for (std::size_t keep : {db_full.size() - 4096, db_full.size() / 2, std::size_t{50}}) {
    putBytes(db, std::vector<std::uint8_t>(db_full.begin(), db_full.begin() + static_cast<std::ptrdiff_t>(keep)));
    expectInputError([&] { drain(db); }, {db.string()});
  }
}

/// Offset of the first Chunk record's fields in our file: magic (8), Header record, then the chunk.
std::size_t firstChunk(const std::vector<std::uint8_t>& b) {
  std::uint64_t header_len;
  std::memcpy(&header_len, b.data() + 9, 8);
  const std::size_t at = 8 + 9 + header_len;
  EXPECT_EQ(b[at], 0x06);
  return at;
}

TEST(Rosbag2BadInput, CorruptChunks) {
  const fs::path dir = smallBag("rosbag2_corrupt", "rosbag2/mcap", "none");
  const fs::path file = dir / "bag_0.mcap";
  const auto good = fileBytes(file);
  const std::size_t chunk = firstChunk(good);
  // A flipped byte in a message's data: the chunk's CRC says so.
  auto b = good;
  b[chunk + 9 + 28 + 4 + 8 + 2000] ^= 0x5a;
  putBytes(file, b);
  expectInputError([&] { drain(dir); }, {file.string(), "CRC", fmt::format("offset {}", chunk)});
  // The records length claims far more than the file holds: no allocation, an error.
  b = good;
  const std::uint64_t huge = 1ull << 60;
  std::memcpy(b.data() + chunk + 9 + 28 + 4, &huge, 8);
  putBytes(file, b);
  expectInputError([&] { drain(dir); }, {file.string(), fmt::format("offset {}", chunk)});
  // The uncompressed size claims more than any chunk may hold.
  b = good;
  std::memcpy(b.data() + chunk + 9 + 16, &huge, 8);
  putBytes(file, b);
  expectInputError([&] { drain(dir); }, {file.string(), "uncompressed"});
}

TEST(Rosbag2BadInput, UnknownCompression) {
  const fs::path dir = smallBag("rosbag2_unknown_comp", "rosbag2/mcap", "zstd");
  const fs::path file = dir / "bag_0.mcap";
  auto b = fileBytes(file);
  const std::size_t chunk = firstChunk(b);
  ASSERT_EQ(std::memcmp(b.data() + chunk + 9 + 28 + 4, "zstd", 4), 0);
  std::memcpy(b.data() + chunk + 9 + 28 + 4, "zstx", 4);
  putBytes(file, b);
  expectInputError([&] { drain(dir); }, {file.string(), "'zstx'", "supported: none, lz4, zstd"});
}

TEST(Rosbag2BadInput, ZstdCorruptionIsCaught) {
  const fs::path dir = smallBag("rosbag2_zstd_corrupt", "rosbag2/mcap", "zstd");
  const fs::path file = dir / "bag_0.mcap";
  auto b = fileBytes(file);
  const std::size_t chunk = firstChunk(b);
  b[chunk + 9 + 28 + 4 + 4 + 8 + 500] ^= 0xff;
  putBytes(file, b);
  expectInputError([&] { drain(dir); }, {file.string(), fmt::format("offset {}", chunk)});
}

TEST(Rosbag2BadInput, RandomDamageNeverCrashes) {
  // Every byte flip, cut or garbage run in a small MCAP and sqlite file: a clean read or an InputError.
  for (const char* storage : {"rosbag2/mcap", "rosbag2/sqlite3"}) {
    BagWriterOptions o;
    o.storage = storage;
    o.compression = std::string(storage) == "rosbag2/mcap" ? "lz4" : "none";
    o.chunk_bytes = 4096;
    auto msgs = makeMessages(2);
    for (auto& m : msgs) m.data.resize(std::min<std::size_t>(m.data.size(), 700));
    const fs::path dir = writeBag(testing::makeTempDir("rosbag2_fuzz") / "bag", o, msgs);
    const fs::path file = dir / (std::string(storage) == "rosbag2/mcap" ? "bag_0.mcap" : "bag_0.db3");
    const auto good = fileBytes(file);
    std::mt19937 rng(11);
    int errors = 0;
    for (int trial = 0; trial < 150; ++trial) {
      auto b = good;
      const std::size_t at = rng() % b.size();
      if (trial % 3 == 0) b.resize(at);
      else if (trial % 3 == 1) b[at] ^= static_cast<std::uint8_t>(1 + rng() % 255);
      else
        for (std::size_t k = at; k < std::min(b.size(), at + 16); ++k) b[k] = static_cast<std::uint8_t>(rng());
      putBytes(file, b);
      try {
        drain(file);
      } catch (const InputError&) {
        ++errors;
      }
    }
    EXPECT_GT(errors, 30) << storage;
  }
}

TEST(Rosbag2BadInput, Metadata) {
  const fs::path dir = smallBag("rosbag2_meta", "rosbag2/sqlite3", "none");
  const fs::path yaml = dir / "metadata.yaml";
  const std::string good = [&] {
    std::ifstream in(yaml);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }();
  auto lineOf = [&](const std::string& text, const std::string& what) {
    const auto at = text.find(what);
    return 1 + std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(at), '\n');
  };
  // A missing file.
  std::string t = good;
  t.replace(t.find("    - bag_0.db3"), 15, "    - gone_0.db3");
  testing::writeFile(yaml, t);
  expectInputError([&] { openBag(dir); },
                   {yaml.string(), fmt::format(":{}:", lineOf(t, "gone_0.db3")), "relative_file_paths", "gone_0.db3"});
  // A broken count.
  t = good;
  t.replace(t.find("  message_count: 80"), 19, "  message_count: lots");
  testing::writeFile(yaml, t);
  expectInputError([&] { openBag(dir); }, {yaml.string(), fmt::format(":{}:", lineOf(t, "lots")), "message_count"});
  // A broken topic entry.
  t = good;
  t.replace(t.find("        type: sensor_msgs/msg/Imu"), 33, "        typo: sensor_msgs/msg/Imu");
  testing::writeFile(yaml, t);
  expectInputError([&] { openBag(dir); }, {yaml.string(), "topics_with_message_count[2].topic_metadata.type"});
  // An unknown storage, and whole-file compression.
  t = good;
  t.replace(t.find("storage_identifier: sqlite3"), 27, "storage_identifier: leveldb");
  testing::writeFile(yaml, t);
  expectInputError([&] { openBag(dir); }, {yaml.string(), "storage_identifier", "leveldb"});
  t = good;
  t.replace(t.find("compression_mode: \"\""), 20, "compression_mode: FILE");
  testing::writeFile(yaml, t);
  expectInputError([&] { openBag(dir); }, {yaml.string(), "compression_mode", "not supported"});
  // YAML that is not YAML.
  testing::writeFile(yaml, "rosbag2_bagfile_information: [\n");
  expectInputError([&] { openBag(dir); }, {yaml.string()});
}

}  // namespace
}  // namespace dlvins::io::bag
