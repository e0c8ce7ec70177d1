// Message codecs against independent truth: ROS 1 bytes as roscpp's own serializer writes them
// (libroscpp-serialization-dev with libsensor-msgs-dev's types), CDR bytes as the XCDR1 rules lay
// them out (worked by hand below), and round trips of every field.
#include <cstring>

#include <gtest/gtest.h>

#include "dlvins/core/error.h"
#include "dlvins/io/bag/ros_messages.h"
#include "support/ros1_reference.h"

namespace dlvins::io::bag {
namespace {

namespace ref = testing::ros1;

TEST(RosMessages, Ros1BytesAreRoscppsOwn) {
  const std::vector<std::uint8_t> pixels = {1, 2, 3, 4, 5, 6};
  const auto ros_image = ref::image({7, 1403636579, 763555584, "cam0"}, 2, 3, "mono8", 0, 3, pixels);
  ImageMsg di;
  di.header = {7, 1403636579763555584LL, "cam0"};
  di.height = 2;
  di.width = 3;
  di.encoding = "mono8";
  di.step = 3;
  di.data = pixels;
  EXPECT_EQ(encodeImage(di, Serialization::ros1), ros_image);
  const ImageMsg back = decodeImage(ros_image, Serialization::ros1);
  EXPECT_EQ(back.header.seq, 7u);
  EXPECT_EQ(back.header.stamp_ns, 1403636579763555584LL);
  EXPECT_EQ(back.header.frame_id, "cam0");
  EXPECT_EQ(back.data, pixels);

  std::array<double, 9> acc_cov{};
  acc_cov[4] = 0.25;
  const auto ros_imu = ref::imu({0, 10, 5, "imu4"}, {0.1, 0.2, 0.3, 0.9}, {}, {-0.0837758, 0.5, 1e-9}, {},
                                {9.81, -0.2, 0.3}, acc_cov);
  ImuMsg dm;
  dm.header = {0, 10 * kNsPerSecond + 5, "imu4"};
  dm.orientation = Eigen::Quaterniond(0.9, 0.1, 0.2, 0.3);
  dm.angular_velocity = {-0.0837758, 0.5, 1e-9};
  dm.linear_acceleration = {9.81, -0.2, 0.3};
  dm.linear_acceleration_covariance = acc_cov;
  EXPECT_EQ(encodeImu(dm, Serialization::ros1), ros_imu);
  const ImuMsg imu = decodeImu(ros_imu, Serialization::ros1);
  EXPECT_EQ(imu.angular_velocity, dm.angular_velocity);
  EXPECT_EQ(imu.linear_acceleration, dm.linear_acceleration);
  EXPECT_EQ(imu.orientation.coeffs(), dm.orientation.coeffs());
  EXPECT_EQ(imu.linear_acceleration_covariance, acc_cov);

  const std::vector<std::uint8_t> png = {0x89, 'P', 'N', 'G'};
  CompressedImageMsg dc;
  dc.header.stamp_ns = kNsPerSecond + 2;
  dc.format = "png";
  dc.data = png;
  EXPECT_EQ(encodeCompressedImage(dc, Serialization::ros1), ref::compressedImage({0, 1, 2, ""}, "png", png));

  const Ros1TypeInfo info = ros1TypeInfo(MessageKind::image);
  EXPECT_EQ(info.type, "sensor_msgs/Image");
  EXPECT_EQ(info.md5sum, "060021388200f6f0f447d0fcd9c64743");
  EXPECT_NE(info.definition.find("MSG: std_msgs/Header"), std::string::npos);
}

TEST(RosMessages, CdrLayoutFollowsTheAlignmentRules) {
  ImageMsg m;
  m.header = {0, 3 * kNsPerSecond + 4, "c"};
  m.height = 1;
  m.width = 2;
  m.encoding = "mono8";
  m.step = 2;
  m.data = {0xAA, 0xBB};
  // Offsets count from the end of the 4-byte encapsulation header.
  const std::vector<std::uint8_t> want = {
      0x00, 0x01, 0x00, 0x00,                          // CDR_LE
      3, 0, 0, 0, 4, 0, 0, 0,                          // stamp: int32 sec, uint32 nanosec
      2, 0, 0, 0, 'c', 0,                              // frame_id: length with NUL
      0, 0,                                            // pad to 4 (offset 18 -> 20)
      1, 0, 0, 0, 2, 0, 0, 0,                          // height, width
      6, 0, 0, 0, 'm', 'o', 'n', 'o', '8', 0,          // encoding
      0,                                               // is_bigendian (offset 38)
      0,                                               // pad to 4 (offset 39 -> 40)
      2, 0, 0, 0,                                      // step
      2, 0, 0, 0, 0xAA, 0xBB};                         // data
  EXPECT_EQ(encodeImage(m, Serialization::cdr), want);
  const ImageMsg back = decodeImage(want, Serialization::cdr);
  EXPECT_EQ(back.header.stamp_ns, m.header.stamp_ns);
  EXPECT_EQ(back.header.frame_id, "c");
  EXPECT_EQ(back.encoding, "mono8");
  EXPECT_EQ(back.data, m.data);

  // Doubles align to 8: after "imu4" (offset 8 + 4 + 5 = 17) the quaternion starts at 24.
  ImuMsg imu;
  imu.header = {0, 1, "imu4"};
  imu.angular_velocity = {1.5, -2.0, 0.25};
  const auto bytes = encodeImu(imu, Serialization::cdr);
  EXPECT_EQ(bytes.size(), 4u + 24 + 8 * (4 + 9 + 3 + 9 + 3 + 9));
  double wx = 0;
  std::memcpy(&wx, bytes.data() + 4 + 24 + 8 * 13, 8);
  EXPECT_EQ(wx, 1.5);
  // Big-endian CDR (encapsulation 0x0000) reads too.
  std::vector<std::uint8_t> be = {0x00, 0x00, 0x00, 0x00, 0, 0, 0, 3, 0, 0, 0, 4, 0, 0, 0, 2, 'c', 0};
  EXPECT_EQ(decodeHeader(be, Serialization::cdr).stamp_ns, 3 * kNsPerSecond + 4);
}

TEST(RosMessages, EncodingsToGreyAndBadInput) {
  ImageMsg m;
  m.height = 1;
  m.width = 2;
  m.encoding = "rgb8";
  m.step = 8;  // padded rows are allowed
  m.data = {255, 0, 0, 0, 0, 255, 0, 0};
  const Image8U g = imageToGray(m);
  ASSERT_EQ(g.pixels.size(), 2u);
  EXPECT_EQ(g.pixels[0], 76);  // BT.601: 0.299 * 255
  EXPECT_EQ(g.pixels[1], 29);  // 0.114 * 255
  m.encoding = "bgr8";
  EXPECT_EQ(imageToGray(m).pixels[0], 29);
  ImageMsg w;
  w.height = 1;
  w.width = 1;
  w.encoding = "mono16";
  w.step = 2;
  w.data = {0x00, 0x80};  // 32768 little-endian
  EXPECT_EQ(imageToGray(w).pixels[0], 128);
  w.is_bigendian = 1;
  w.data = {0x80, 0x00};
  EXPECT_EQ(imageToGray(w).pixels[0], 128);
  w.encoding = "bayer_rggb8";
  EXPECT_THROW(imageToGray(w), InputError);
  w.encoding = "mono8";
  w.step = 1;
  w.data.clear();
  EXPECT_THROW(imageToGray(w), InputError);
  // A length that claims more than is there: an error, not an allocation of 4 GB.
  std::vector<std::uint8_t> bad = encodeImage(grayToImage(Image8U{2, 1, 1, {1, 2}}, 5, "x"), Serialization::ros1);
  bad[bad.size() - 6] = 0xFF;
  bad[bad.size() - 5] = 0xFF;
  bad[bad.size() - 4] = 0xFF;
  bad[bad.size() - 3] = 0x7F;
  EXPECT_THROW(decodeImage(bad, Serialization::ros1), InputError);
  EXPECT_THROW(decodeImu(std::vector<std::uint8_t>{1, 2, 3}, Serialization::cdr), InputError);
  CompressedImageMsg c;
  c.format = "jpeg";
  c.data = {1, 2, 3};
  EXPECT_THROW(compressedToGray(c), InputError);
}

}  // namespace
}  // namespace dlvins::io::bag
