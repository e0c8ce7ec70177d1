// Placeholder until the rosbag2 container lands (replaced as a whole by its implementation).
#include "dlvins/core/error.h"
#include "dlvins/io/bag/bag_reader.h"

namespace dlvins::io::bag {

std::unique_ptr<BagReader> openRosbag2(const std::filesystem::path& path) {
  throw InputError("rosbag2 bags are not supported by this build yet", {path.string(), 0, ""});
}

std::unique_ptr<BagWriter> createRosbag2(const std::filesystem::path& path, const BagWriterOptions&) {
  throw InputError("rosbag2 bags are not supported by this build yet", {path.string(), 0, ""});
}

}  // namespace dlvins::io::bag
