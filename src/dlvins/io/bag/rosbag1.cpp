// Placeholder until the rosbag1 container lands (replaced as a whole by its implementation).
#include "dlvins/core/error.h"
#include "dlvins/io/bag/bag_reader.h"

namespace dlvins::io::bag {

std::unique_ptr<BagReader> openRosbag1(const std::filesystem::path& path) {
  throw InputError("rosbag1 bags are not supported by this build yet", {path.string(), 0, ""});
}

std::unique_ptr<BagWriter> createRosbag1(const std::filesystem::path& path, const BagWriterOptions&) {
  throw InputError("rosbag1 bags are not supported by this build yet", {path.string(), 0, ""});
}

}  // namespace dlvins::io::bag
