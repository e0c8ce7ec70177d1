#pragma once
/// \file
/// ROS 1 messages serialized by roscpp itself (libroscpp-serialization-dev + libsensor-msgs-dev),
/// the independent truth for dlvins's own codecs and bag containers. ROS 1's generated message
/// headers need C++17 (std::allocator<void>::rebind is gone in C++20): the implementation is a
/// C++17 translation unit and this header is plain C++17 too.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace dlvins::testing::ros1 {

struct Header {
  std::uint32_t seq = 0;
  std::uint32_t sec = 0, nsec = 0;
  std::string frame_id;
};

std::vector<std::uint8_t> image(const Header& h, std::uint32_t height, std::uint32_t width, const std::string& encoding,
                                std::uint8_t is_bigendian, std::uint32_t step, const std::vector<std::uint8_t>& data);
std::vector<std::uint8_t> compressedImage(const Header& h, const std::string& format, const std::vector<std::uint8_t>& data);
/// q = (x, y, z, w); covariances row-major.
std::vector<std::uint8_t> imu(const Header& h, const std::array<double, 4>& q, const std::array<double, 9>& q_cov,
                              const std::array<double, 3>& gyr, const std::array<double, 9>& gyr_cov,
                              const std::array<double, 3>& acc, const std::array<double, 9>& acc_cov);

}  // namespace dlvins::testing::ros1
