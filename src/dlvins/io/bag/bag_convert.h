#pragma once
/// \file
/// Moving data between tools: a bag (ROS 1 or ROS 2) to an EuRoC/ASL folder, an EuRoC folder to a
/// bag (ROS 1 through Debian's rosbag library, or rosbag2 sqlite3 / MCAP), and a bag's summary
/// (`dlvins convert`, `dlvins info`). Images are lossless both ways: mono8 pixels to PNG files
/// and back, or a folder's PNG files' own bytes as sensor_msgs/CompressedImage; IMU values are
/// written with the shortest decimal text that reads back to the same double.

#include <filesystem>
#include <string>
#include <vector>

#include "dlvins/io/bag/bag_reader.h"
#include "dlvins/io/source.h"

namespace dlvins::io::bag {

struct TopicSummary {
  std::string name, type;
  std::uint64_t messages = 0;
  double rate_hz = 0.0;  ///< (messages - 1) / span of receive times; 0 with fewer than 2
  Timestamp first_ns = 0, last_ns = 0;
};

struct BagSummary {
  std::string path, storage;
  Timestamp start_ns = 0, end_ns = 0;
  std::uint64_t messages = 0;
  std::vector<TopicSummary> topics;
};

BagSummary summarizeBag(const BagReader& bag);
/// The summary as `dlvins info` prints it.
std::string formatBagSummary(const BagSummary& summary);

struct ConvertStats {
  std::uint64_t images = 0, imu = 0, skipped = 0;  ///< written; messages of other topics not written
};

/// Bag to EuRoC: the topics `options.topics.*` (cam0, cam1 when present in the bag, imu) to
/// mav0/cam0, cam1, imu0 (data.csv + PNG files named by stamp); stamps as `options.stamp` says.
/// With `options.calibration`, its sensor.yaml files are copied in so the folder is complete.
/// `out` must not exist or be empty. InputError naming the bag, topic and message on bad input.
ConvertStats bagToEuroc(BagReader& bag, const SourceOptions& options, const std::filesystem::path& out);

struct EurocToBagOptions {
  BagWriterOptions writer;
  /// "raw" = sensor_msgs/Image mono8; "png" = sensor_msgs/CompressedImage with the PNG files' bytes.
  std::string images = "raw";
};
/// EuRoC folder to a bag: every camera's images (all rows of camN/data.csv, not only synchronized
/// pairs) and every IMU row, on `options.topics.*`, receive time = stamp.
ConvertStats eurocToBag(const std::filesystem::path& dataset, const SourceOptions& options,
                        const std::filesystem::path& out, const EurocToBagOptions& bag_options);

}  // namespace dlvins::io::bag
