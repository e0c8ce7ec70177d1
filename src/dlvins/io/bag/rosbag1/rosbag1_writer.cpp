// The ROS 1 bag writer: Debian's rosbag::Bag writes the file (chunks, connection records, index),
// fed already serialized messages through a message type whose ROS serialization copies them.

#include <rosbag/bag.h>
#include <rosbag/exceptions.h>

#include <cstring>
#include <ios>
#include <limits>
#include <map>
#include <memory>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "dlvins/core/error.h"
#include "dlvins/io/bag/bag_reader.h"
#include "dlvins/io/bag/ros_messages.h"

namespace dlvins::io::bag {
namespace {

struct TopicDef {
  std::string name, type, md5sum, definition;
};

/// One serialized message with its connection's type: what rosbag::Bag::write serializes.
struct RawMessage {
  const TopicDef* topic = nullptr;
  const std::vector<std::uint8_t>* bytes = nullptr;
};

}  // namespace
}  // namespace dlvins::io::bag

namespace ros {
namespace message_traits {
template <>
struct MD5Sum<dlvins::io::bag::RawMessage> {
  static const char* value(const dlvins::io::bag::RawMessage& m) { return m.topic->md5sum.c_str(); }
};
template <>
struct DataType<dlvins::io::bag::RawMessage> {
  static const char* value(const dlvins::io::bag::RawMessage& m) { return m.topic->type.c_str(); }
};
template <>
struct Definition<dlvins::io::bag::RawMessage> {
  static const char* value(const dlvins::io::bag::RawMessage& m) { return m.topic->definition.c_str(); }
};
}  // namespace message_traits
namespace serialization {
template <>
struct Serializer<dlvins::io::bag::RawMessage> {
  template <typename Stream>
  static void write(Stream& stream, const dlvins::io::bag::RawMessage& m) {
    if (!m.bytes->empty())
      std::memcpy(stream.advance(std::uint32_t(m.bytes->size())), m.bytes->data(), m.bytes->size());
  }
  static std::uint32_t serializedLength(const dlvins::io::bag::RawMessage& m) { return std::uint32_t(m.bytes->size()); }
};
}  // namespace serialization
}  // namespace ros

namespace dlvins::io::bag {
namespace {

class Rosbag1Writer final : public BagWriter {
 public:
  Rosbag1Writer(const std::filesystem::path& path, const BagWriterOptions& options) : path_(path) {
    rosbag::compression::CompressionType compression = rosbag::compression::Uncompressed;
    if (options.compression == "lz4")
      compression = rosbag::compression::LZ4;
    else if (options.compression == "bz2")
      compression = rosbag::compression::BZ2;
    else if (options.compression != "none")
      throw InputError(fmt::format("unknown rosbag1 compression '{}' (none, lz4, bz2)", options.compression),
                       {path.string(), 0, "compression"});
    if (options.chunk_bytes == 0 || options.chunk_bytes > std::numeric_limits<std::uint32_t>::max())
      throw InputError(fmt::format("chunk size {} bytes out of range (1 .. 4 GiB)", options.chunk_bytes),
                       {path.string(), 0, "chunk_bytes"});
    guard("open", [&] {
      bag_.open(path.string(), rosbag::bagmode::Write);
      bag_.setCompression(compression);
      bag_.setChunkThreshold(std::uint32_t(options.chunk_bytes));
    });
  }

  ~Rosbag1Writer() override {
    try {
      close();
    } catch (const std::exception& e) {
      spdlog::error("{}", e.what());
    }
  }

  std::size_t addTopic(const std::string& name, const std::string& type, const std::string& definition) override {
    for (const auto& t : topics_)
      if (t->name == name) throw InputError(fmt::format("topic '{}' added twice", name), {path_.string(), 0, "topic"});
    // A ROS 2 name ("sensor_msgs/msg/Image") becomes the ROS 1 one, with its MD5 sum and definition;
    // other types get md5sum "*" (any).
    const MessageKind kind = messageKind(type);
    Ros1TypeInfo info = kind == MessageKind::other ? Ros1TypeInfo{type, "*", definition} : ros1TypeInfo(kind);
    if (!definition.empty()) info.definition = definition;
    auto def = std::make_unique<TopicDef>(
        TopicDef{name, std::move(info.type), std::move(info.md5sum), std::move(info.definition)});
    topics_.push_back(std::move(def));
    return topics_.size() - 1;
  }

  void write(std::size_t topic, Timestamp receive_ns, const std::vector<std::uint8_t>& data) override {
    if (topic >= topics_.size())
      throw InputError(fmt::format("topic index {} out of range ({} topics)", topic, topics_.size()),
                       {path_.string(), 0, "topic"});
    const TopicDef& def = *topics_[topic];
    // ROS 1 times are uint32 seconds; rosbag refuses time 0 (its TIME_MIN is 1 ns).
    if (receive_ns <= 0 || receive_ns / 1000000000 > std::numeric_limits<std::uint32_t>::max())
      throw InputError(
          fmt::format("message {}: receive time {} ns outside ROS 1 time (1 ns .. 2^32 s)", counts_[topic], receive_ns),
          {path_.string(), 0, def.name});
    if (closed_) throw InputError("write after close", {path_.string(), 0, def.name});
    ros::Time t;
    t.fromNSec(std::uint64_t(receive_ns));
    const RawMessage message{&def, &data};
    guard(
        fmt::format("message {}", counts_[topic]), [&] { bag_.write(def.name, t, message); }, def.name);
    ++counts_[topic];
  }

  void close() override {
    if (closed_) return;
    closed_ = true;
    guard("close", [&] { bag_.close(); });
  }

 private:
  /// Runs `f`, turning the library's exceptions into InputError naming the file (and topic).
  template <class F>
  void guard(const std::string& what, F&& f, const std::string& topic = "") {
    try {
      f();
    } catch (const rosbag::BagException& e) {
      throw InputError(fmt::format("rosbag: {}: {}", what, e.what()), {path_.string(), 0, topic});
    } catch (const ros::Exception& e) {
      throw InputError(fmt::format("rosbag: {}: {}", what, e.what()), {path_.string(), 0, topic});
    } catch (const std::ios_base::failure& e) {
      throw InputError(fmt::format("rosbag: {}: {}", what, e.what()), {path_.string(), 0, topic});
    }
  }

  std::filesystem::path path_;
  rosbag::Bag bag_;
  std::vector<std::unique_ptr<TopicDef>> topics_;  ///< stable addresses: rosbag keeps none, but RawMessage points here
  std::map<std::size_t, std::uint64_t> counts_;
  bool closed_ = false;
};

}  // namespace

std::unique_ptr<BagWriter> createRosbag1(const std::filesystem::path& path, const BagWriterOptions& options) {
  return std::make_unique<Rosbag1Writer>(path, options);
}

}  // namespace dlvins::io::bag
