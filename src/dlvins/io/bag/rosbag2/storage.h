#pragma once
/// \file
/// The storage files of a rosbag2 bag (one .db3 or .mcap each), behind one small interface that
/// the bag reader (rosbag2.cpp) merges into one time-ordered stream over split files. Internal to
/// io/bag/; users go through BagReader / BagWriter.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "dlvins/core/timestamp.h"

namespace dlvins::io::bag::rosbag2 {

/// A topic as one storage file knows it (counts and times over that file only).
struct FileTopic {
  std::string name, type, serialization, definition;
  std::uint64_t count = 0;
  Timestamp first_ns = 0, last_ns = 0;
};

struct FileMessage {
  std::size_t topic = 0;  ///< index into StorageFileReader::topics()
  Timestamp time_ns = 0;
  std::vector<std::uint8_t> data;
};

class StorageFileReader {
 public:
  virtual ~StorageFileReader() = default;
  virtual const std::filesystem::path& path() const = 0;
  virtual const std::vector<FileTopic>& topics() const = 0;
  /// Per topic, how many of its messages have a time before `t_ns` (for BagMessage::index after a seek).
  virtual std::vector<std::uint64_t> countBefore(Timestamp t_ns) = 0;
  /// Restricts next() to the topics with `wanted[i]` and times in [begin, end) (end 0 = none), from the start.
  virtual void select(const std::vector<bool>& wanted, Timestamp begin_ns, Timestamp end_ns) = 0;
  /// The next selected message in time order (ties in stored order); nullopt at the end.
  virtual std::optional<FileMessage> next() = 0;
  /// Frees what reading holds (buffers, caches) once next() has returned nullopt; select() starts over.
  virtual void release() {}
};

class StorageFileWriter {
 public:
  virtual ~StorageFileWriter() = default;
  /// Topic ids are dense, from 0, in the order added.
  virtual void addTopic(std::size_t id, const std::string& name, const std::string& type, const std::string& definition) = 0;
  virtual void write(std::size_t topic, Timestamp time_ns, const std::vector<std::uint8_t>& data) = 0;
  /// `metadata_yaml`: the bag's metadata as rosbag2 also stores it inside a .db3 (ignored by MCAP).
  virtual void close(const std::string& metadata_yaml) = 0;
};

std::unique_ptr<StorageFileReader> openSqliteFile(const std::filesystem::path& path);
std::unique_ptr<StorageFileReader> openMcapFile(const std::filesystem::path& path);
std::unique_ptr<StorageFileWriter> createSqliteFile(const std::filesystem::path& path);
/// compression "none", "lz4" or "zstd"; chunks of about `chunk_bytes` uncompressed.
std::unique_ptr<StorageFileWriter> createMcapFile(const std::filesystem::path& path, const std::string& compression,
                                                  std::size_t chunk_bytes);

}  // namespace dlvins::io::bag::rosbag2
