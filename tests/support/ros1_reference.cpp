// Compiled as C++17 (see ros1_reference.h).
#include "support/ros1_reference.h"

#include <ros/serialization.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>

namespace dlvins::testing::ros1 {
namespace {

template <class M>
std::vector<std::uint8_t> bytes(const M& m) {
  std::vector<std::uint8_t> out(ros::serialization::serializationLength(m));
  ros::serialization::OStream stream(out.data(), static_cast<std::uint32_t>(out.size()));
  ros::serialization::serialize(stream, m);
  return out;
}

std_msgs::Header header(const Header& h) {
  std_msgs::Header r;
  r.seq = h.seq;
  r.stamp = ros::Time(h.sec, h.nsec);
  r.frame_id = h.frame_id;
  return r;
}

}  // namespace

std::vector<std::uint8_t> image(const Header& h, std::uint32_t height, std::uint32_t width, const std::string& encoding,
                                std::uint8_t is_bigendian, std::uint32_t step, const std::vector<std::uint8_t>& data) {
  sensor_msgs::Image m;
  m.header = header(h);
  m.height = height;
  m.width = width;
  m.encoding = encoding;
  m.is_bigendian = is_bigendian;
  m.step = step;
  m.data = data;
  return bytes(m);
}

std::vector<std::uint8_t> compressedImage(const Header& h, const std::string& format, const std::vector<std::uint8_t>& data) {
  sensor_msgs::CompressedImage m;
  m.header = header(h);
  m.format = format;
  m.data = data;
  return bytes(m);
}

std::vector<std::uint8_t> imu(const Header& h, const std::array<double, 4>& q, const std::array<double, 9>& q_cov,
                              const std::array<double, 3>& gyr, const std::array<double, 9>& gyr_cov,
                              const std::array<double, 3>& acc, const std::array<double, 9>& acc_cov) {
  sensor_msgs::Imu m;
  m.header = header(h);
  m.orientation.x = q[0];
  m.orientation.y = q[1];
  m.orientation.z = q[2];
  m.orientation.w = q[3];
  m.angular_velocity.x = gyr[0];
  m.angular_velocity.y = gyr[1];
  m.angular_velocity.z = gyr[2];
  m.linear_acceleration.x = acc[0];
  m.linear_acceleration.y = acc[1];
  m.linear_acceleration.z = acc[2];
  for (int i = 0; i < 9; ++i) {
    m.orientation_covariance[i] = q_cov[i];
    m.angular_velocity_covariance[i] = gyr_cov[i];
    m.linear_acceleration_covariance[i] = acc_cov[i];
  }
  return bytes(m);
}

}  // namespace dlvins::testing::ros1
