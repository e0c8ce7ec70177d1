#include "dlvins/io/bag/bag_reader.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "dlvins/core/error.h"

namespace dlvins::io::bag {
namespace fs = std::filesystem;

std::size_t BagReader::topicIndex(const std::string& name) const {
  const auto& list = topics();
  std::vector<std::string> names;
  for (std::size_t i = 0; i < list.size(); ++i) {
    if (list[i].name == name) return i;
    names.push_back(fmt::format("{} ({}, {})", list[i].name, list[i].type, list[i].message_count));
  }
  throw InputError(fmt::format("no topic '{}' in the bag; its topics: {}", name,
                               names.empty() ? std::string("none") : fmt::format("{}", fmt::join(names, ", "))),
                   {path().string(), 0, "topic"});
}

bool looksLikeRosbag1(const fs::path& path) { return fs::is_regular_file(path) && path.extension() == ".bag"; }

bool looksLikeRosbag2(const fs::path& path) {
  if (fs::is_directory(path)) return fs::is_regular_file(path / "metadata.yaml");
  return fs::is_regular_file(path) && (path.extension() == ".db3" || path.extension() == ".mcap");
}

std::unique_ptr<BagReader> openBag(const fs::path& path) {
  if (!fs::exists(path)) throw InputError("bag not found", {path.string(), 0, ""});
  if (looksLikeRosbag1(path)) return openRosbag1(path);
  if (looksLikeRosbag2(path)) return openRosbag2(path);
  throw InputError("not a bag: expected a ROS 1 .bag file, a rosbag2 folder with metadata.yaml, or a .db3 / .mcap file",
                   {path.string(), 0, ""});
}

std::unique_ptr<BagWriter> createBag(const fs::path& path, const BagWriterOptions& options) {
  if (options.storage == "rosbag1") return createRosbag1(path, options);
  if (options.storage == "rosbag2/sqlite3" || options.storage == "rosbag2/mcap") return createRosbag2(path, options);
  throw InputError(fmt::format("unknown bag storage '{}' (rosbag1, rosbag2/sqlite3, rosbag2/mcap)", options.storage),
                   {"", 0, "storage"});
}

}  // namespace dlvins::io::bag
