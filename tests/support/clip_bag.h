#pragma once
/// \file
/// ROS 1 bags of a real EuRoC clip (e.g. ../shared/data/euroc_MH_01_easy_clip/mav0), written by
/// Debian's ROS library itself (rosbag::Bag::write of sensor_msgs::Image / CompressedImage / Imu
/// objects): the independent reference our bag reader and the bag source are tested against.
/// Header stamps and receive times are the clip's timestamps; images are cam0/cam1's PNGs as
/// OpenCV reads them unchanged (mono8), or the PNG files' own bytes (format "png", so the pixels
/// decode exactly as the folder's), or JPEG (OpenCV, quality 95); IMU rows are imu0/data.csv's.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace dlvins::testing {

struct ClipBagOptions {
  std::string compression = "none";  ///< chunks: none, lz4, bz2
  std::string images = "raw";        ///< raw (sensor_msgs/Image mono8), png, jpeg (sensor_msgs/CompressedImage)
  std::size_t first_frame = 0;       ///< first cam0/cam1 row of the clip
  std::size_t frames = 0;            ///< stereo frames to write (0 = to the end of the clip)
  bool imu = true;                   ///< imu0 rows within the frames' span (from 50 ms before the first frame)
  std::string cam0_topic = "/cam0/image_raw", cam1_topic = "/cam1/image_raw", imu_topic = "/imu0";
  std::uint32_t chunk_bytes = 768 * 1024;  ///< rosbag's chunk threshold
  bool keep_bytes = true;                  ///< keep each message's serialized bytes in the result
  /// Write every image message `repeat` times over, each copy `repeat_period_ns` later (a big bag
  /// for memory measurements); 1 = the clip as it is.
  std::size_t repeat = 1;
  std::int64_t repeat_period_ns = 0;
};

/// One message as written, in write order.
struct ClipBagMessage {
  std::string topic;
  std::int64_t t_ns = 0;            ///< receive time = header stamp
  std::uint64_t size = 0;           ///< serialized bytes
  std::uint64_t hash = 0;           ///< FNV-1a of the serialized bytes
  std::vector<std::uint8_t> bytes;  ///< serialized message (when keep_bytes)
};

struct ClipBag {
  std::filesystem::path path;
  std::vector<ClipBagMessage> messages;  ///< in write order (cam0, cam1 of a frame, then IMU rows up to the next frame)
  std::uint64_t bytes = 0;               ///< file size
};

/// Writes `bag` from the clip folder `mav0` (with cam0/, cam1/, imu0/). Throws std::runtime_error
/// when the clip cannot be read.
ClipBag writeClipBag(const std::filesystem::path& mav0, const std::filesystem::path& bag,
                     const ClipBagOptions& options);

/// FNV-1a 64 of bytes (as ClipBagMessage::hash).
std::uint64_t fnv1a(const std::uint8_t* data, std::size_t size);

}  // namespace dlvins::testing
