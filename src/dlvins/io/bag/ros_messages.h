#pragma once
/// \file
/// The three message types dlvins reads from bags, decoded from (and encoded to) both wire formats:
/// ROS 1 serialization (little-endian, packed, strings as uint32 length + bytes) and ROS 2's CDR
/// (a 4-byte encapsulation header, then little- or big-endian fields aligned to their size relative
/// to the end of that header, strings with their terminating NUL counted in the length).
/// `sensor_msgs/Image`, `sensor_msgs/CompressedImage`, `sensor_msgs/Imu` (also as
/// `sensor_msgs/msg/...`). ROS 1 headers carry a `seq` that ROS 2's do not; it is 0 after CDR.
///
/// Decoding errors are InputError with the message text "<what>: <why>" and no location; the
/// caller (the bag source) adds the file, topic and message index.

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "dlvins/core/image.h"
#include "dlvins/core/timestamp.h"
#include "dlvins/io/bag/bag_reader.h"

namespace dlvins::io::bag {

struct RosHeader {
  std::uint32_t seq = 0;  ///< ROS 1 only
  Timestamp stamp_ns = 0;
  std::string frame_id;
};

struct ImageMsg {
  RosHeader header;
  std::uint32_t height = 0, width = 0;
  std::string encoding;  ///< mono8, mono16, bgr8, rgb8, bgra8, rgba8, 8UC1, 16UC1 are read
  std::uint8_t is_bigendian = 0;
  std::uint32_t step = 0;  ///< bytes per row
  std::vector<std::uint8_t> data;
};

struct CompressedImageMsg {
  RosHeader header;
  std::string format;  ///< e.g. "jpeg", "png", "mono8; jpeg compressed mono8"
  std::vector<std::uint8_t> data;
};

struct ImuMsg {
  RosHeader header;
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
  std::array<double, 9> orientation_covariance{};
  Eigen::Vector3d angular_velocity = Eigen::Vector3d::Zero();  ///< [rad/s]
  std::array<double, 9> angular_velocity_covariance{};
  Eigen::Vector3d linear_acceleration = Eigen::Vector3d::Zero();  ///< [m/s^2]
  std::array<double, 9> linear_acceleration_covariance{};
};

/// Which of the supported types a bag's type name is ("sensor_msgs/Image" or
/// "sensor_msgs/msg/Image", ...); `other` for anything else.
enum class MessageKind { image, compressed_image, imu, other };
MessageKind messageKind(const std::string& type);

ImageMsg decodeImage(std::span<const std::uint8_t> bytes, Serialization serialization);
CompressedImageMsg decodeCompressedImage(std::span<const std::uint8_t> bytes, Serialization serialization);
ImuMsg decodeImu(std::span<const std::uint8_t> bytes, Serialization serialization);
/// Only the header (the first field of all three types), for pairing without decoding pixels.
RosHeader decodeHeader(std::span<const std::uint8_t> bytes, Serialization serialization);

/// CDR is written little-endian (encapsulation CDR_LE, as rosbag2 records on x86 and ARM).
std::vector<std::uint8_t> encodeImage(const ImageMsg& message, Serialization serialization);
std::vector<std::uint8_t> encodeCompressedImage(const CompressedImageMsg& message, Serialization serialization);
std::vector<std::uint8_t> encodeImu(const ImuMsg& message, Serialization serialization);

/// ROS 1 type name, MD5 sum and full message definition (with its dependencies, as rosbag records
/// it in a connection header) of a supported kind.
struct Ros1TypeInfo {
  std::string type, md5sum, definition;
};
Ros1TypeInfo ros1TypeInfo(MessageKind kind);
/// ROS 2 type name ("sensor_msgs/msg/Image", ...).
std::string ros2TypeName(MessageKind kind);

/// The image as 8-bit grey, as the extractors expect: mono8 as is, mono16/16UC1 scaled by 1/256
/// (the high byte), colour to luminance (OpenCV's BT.601 weights, as cv::imread's grey decoding).
/// InputError "unsupported image encoding 'X' (supported: ...)" or on a step/size mismatch.
Image8U imageToGray(const ImageMsg& message);
/// Decodes a compressed image (jpeg, png, anything cv::imdecode reads) to 8-bit grey.
Image8U compressedToGray(const CompressedImageMsg& message);
/// A mono8 ImageMsg of an 8-bit grey image (what `dlvins convert` writes).
ImageMsg grayToImage(const Image8U& image, Timestamp stamp_ns, const std::string& frame_id);

}  // namespace dlvins::io::bag
