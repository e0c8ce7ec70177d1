#pragma once
/// \file
/// rosbag2's metadata.yaml (versions 1 to 9): what the reader needs from it, and the writer's
/// file as rosbag2 (version 8) writes it, so that `ros2 bag info` reads our bags.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "dlvins/core/timestamp.h"

namespace dlvins::io::bag::rosbag2 {

struct MetadataTopic {
  std::string name, type, serialization_format = "cdr";
  std::uint64_t message_count = 0;
};

struct MetadataFile {
  std::string path;
  Timestamp starting_ns = 0, duration_ns = 0;
  std::uint64_t message_count = 0;
};

struct Metadata {
  int version = 8;
  std::string storage_identifier;  ///< "sqlite3" or "mcap"
  Timestamp starting_ns = 0, duration_ns = 0;
  std::uint64_t message_count = 0;
  std::vector<MetadataTopic> topics;
  std::string compression_format, compression_mode;
  std::vector<std::string> relative_file_paths;
  std::vector<MetadataFile> files;
  /// 1-based line of each relative_file_paths entry (0 when unknown), for errors about the files.
  std::vector<int> file_lines;
};

/// Reads `<folder>/metadata.yaml`; InputError naming metadata.yaml, the line and the field for a
/// missing or malformed field.
Metadata readMetadata(const std::filesystem::path& yaml_file);
/// The YAML text rosbag2 writes (version 8 layout).
std::string formatMetadata(const Metadata& metadata);

}  // namespace dlvins::io::bag::rosbag2
