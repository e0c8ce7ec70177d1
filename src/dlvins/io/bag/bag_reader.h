#pragma once
/// \file
/// ROS bags without ROS: one interface over every container dlvins reads (ROS 1 bag format 2.0;
/// ROS 2 rosbag2 folders with sqlite3 or MCAP storage) and writes. A reader yields each message's
/// topic, receive time and serialized bytes in receive-time order across topics, reading the file
/// piece by piece (never the whole bag into memory); the messages' contents are decoded by
/// io/bag/ros_messages.h (ROS 1 serialization or CDR, as the topic says). The sensor source on top
/// (io/bag/bag_source.h) turns the camera and IMU topics into dlvins measurements.
///
/// Errors are InputError naming the file (the container file, not only the folder), and where it
/// applies the topic (field) and the message's 0-based index on its topic or the byte offset
/// (as "message N" / "offset N" in the message text).

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "dlvins/core/timestamp.h"

namespace dlvins::io::bag {

/// How a topic's messages are serialized.
enum class Serialization { ros1, cdr };

struct TopicInfo {
  std::string name;               ///< e.g. "/cam0/image_raw"
  std::string type;               ///< as the bag names it: "sensor_msgs/Image" (ROS 1), "sensor_msgs/msg/Image" (ROS 2)
  Serialization serialization = Serialization::ros1;
  std::uint64_t message_count = 0;
  Timestamp first_ns = 0, last_ns = 0;  ///< receive times of its first and last message (0 when it has none)
  std::string definition;         ///< message definition text when the bag stores one (ROS 1 connections, MCAP schemas)
  std::string md5sum;             ///< ROS 1: the connection's MD5 sum of the definition ("*" = any); empty for ROS 2
};

struct BagMessage {
  std::size_t topic = 0;          ///< index into BagReader::topics()
  Timestamp receive_ns = 0;       ///< the time the recorder received it (bag time)
  std::uint64_t index = 0;        ///< 0-based index of this message among its topic's messages in the whole bag
  std::vector<std::uint8_t> data; ///< serialized message (ROS 1 bytes, or CDR with its 4-byte encapsulation header)
};

class BagReader {
 public:
  virtual ~BagReader() = default;
  /// The bag as opened (a .bag file, a rosbag2 folder or one of its storage files).
  virtual const std::filesystem::path& path() const = 0;
  /// "rosbag1", "rosbag2/sqlite3" or "rosbag2/mcap".
  virtual std::string storage() const = 0;
  /// Every topic of the bag (also those with no messages), with counts and time span.
  virtual const std::vector<TopicInfo>& topics() const = 0;
  /// Restricts next() to `topic_indices` (every topic when empty) and receive times in
  /// [begin_ns, end_ns) (end 0 = no end), and starts over at the first such message. Uses the
  /// bag's index (chunk info, MCAP summary, sqlite's timestamp column) to seek, so a start far into
  /// the bag does not read what lies before it. `BagMessage::index` stays the index in the whole bag.
  virtual void select(const std::vector<std::size_t>& topic_indices, Timestamp begin_ns, Timestamp end_ns) = 0;
  /// The next selected message in receive-time order (ties in the bag's stored order); nullopt at
  /// the end. InputError on a truncated or corrupt file, an unknown compression, ...
  virtual std::optional<BagMessage> next() = 0;

  /// The index of the topic named `name`; InputError naming the bag, field `topic`, that lists the
  /// topics that do exist when there is none.
  std::size_t topicIndex(const std::string& name) const;
};

/// Opens a ROS 1 .bag file, a rosbag2 folder (with metadata.yaml; split bags: every file in
/// relative_file_paths, in order) or a single .db3 / .mcap file. InputError when it is none of them.
std::unique_ptr<BagReader> openBag(const std::filesystem::path& path);
/// Whether `path` looks like a ROS 1 bag (.bag file) / a rosbag2 bag (folder with metadata.yaml,
/// or a .db3 / .mcap file).
bool looksLikeRosbag1(const std::filesystem::path& path);
bool looksLikeRosbag2(const std::filesystem::path& path);

/// Registration points for the container implementations (one each; defined beside them).
std::unique_ptr<BagReader> openRosbag1(const std::filesystem::path& path);
std::unique_ptr<BagReader> openRosbag2(const std::filesystem::path& path);

/// Writing, for `dlvins convert` and for tests.
struct BagWriterOptions {
  /// "rosbag1": compression "none", "lz4" or "bz2" (chunks); "rosbag2/sqlite3": "none";
  /// "rosbag2/mcap": "none", "lz4" or "zstd" (chunks).
  std::string storage = "rosbag1";
  std::string compression = "none";
  std::size_t chunk_bytes = 768 * 1024;  ///< chunk size before compression (rosbag1, mcap)
  /// rosbag2: start a new file ("<name>_<n>.db3" / ".mcap", all listed in metadata.yaml) when the
  /// current one holds this many bytes of messages (0 = one file).
  std::uint64_t split_bytes = 0;
};

class BagWriter {
 public:
  virtual ~BagWriter() = default;
  /// Declares a topic; `definition` is the message definition text (ROS 1 needs it with its md5).
  virtual std::size_t addTopic(const std::string& name, const std::string& type, const std::string& definition = "") = 0;
  /// Appends one message, serialized as the storage expects (ROS 1 bytes for rosbag1, CDR for rosbag2).
  virtual void write(std::size_t topic, Timestamp receive_ns, const std::vector<std::uint8_t>& data) = 0;
  /// Writes the index / summary / metadata.yaml. Also done by the destructor (errors then only logged).
  virtual void close() = 0;
};

/// `path`: the .bag file (rosbag1) or the bag folder to create (rosbag2; must not exist or be empty).
std::unique_ptr<BagWriter> createBag(const std::filesystem::path& path, const BagWriterOptions& options);
std::unique_ptr<BagWriter> createRosbag1(const std::filesystem::path& path, const BagWriterOptions& options);
std::unique_ptr<BagWriter> createRosbag2(const std::filesystem::path& path, const BagWriterOptions& options);

}  // namespace dlvins::io::bag
