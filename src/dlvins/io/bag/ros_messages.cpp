#include "dlvins/io/bag/ros_messages.h"

#include <algorithm>
#include <bit>
#include <cstring>

#include <fmt/format.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
// Only the message traits (type names, MD5 sums, definitions) of Debian's libsensor-msgs-dev:
// header-only, nothing of ROS is linked for them.
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>

#include "dlvins/core/error.h"
#include "dlvins/io/image_io.h"

namespace dlvins::io::bag {
namespace {

static_assert(std::endian::native == std::endian::little, "the codecs assume a little-endian host");

// Reads one message. ROS 1: packed little-endian. CDR: after the 4-byte encapsulation header,
// each primitive is aligned to its size relative to the end of that header.
class Decoder {
 public:
  Decoder(std::span<const std::uint8_t> bytes, Serialization s, const char* what) : bytes_(bytes), cdr_(s == Serialization::cdr), what_(what) {
    if (cdr_) {
      if (bytes_.size() < 4) fail("shorter than the CDR encapsulation header");
      // 0x00 0x00 = CDR big-endian, 0x00 0x01 = CDR little-endian (also PL_CDR 0x02/0x03).
      if (bytes_[0] != 0 || bytes_[1] > 3) fail(fmt::format("unknown CDR encapsulation {:02x}{:02x}", bytes_[0], bytes_[1]));
      big_ = (bytes_[1] & 1) == 0;
      origin_ = pos_ = 4;
    }
  }
  [[noreturn]] void fail(const std::string& why) const {
    throw InputError(fmt::format("{}: {} (at byte {} of {})", what_, why, pos_, bytes_.size()));
  }
  template <class T>
  T number() {
    align(sizeof(T));
    need(sizeof(T));
    T v;
    std::memcpy(&v, bytes_.data() + pos_, sizeof(T));
    if (big_) v = byteswap(v);
    pos_ += sizeof(T);
    return v;
  }
  std::string string() {
    const std::uint32_t n = number<std::uint32_t>();
    need(n);
    std::size_t len = n;
    if (cdr_) {
      if (n == 0) fail("CDR string without its terminating NUL");
      if (bytes_[pos_ + n - 1] != 0) fail("CDR string not NUL-terminated");
      len = n - 1;
    }
    std::string s(reinterpret_cast<const char*>(bytes_.data() + pos_), len);
    pos_ += n;
    return s;
  }
  std::vector<std::uint8_t> byteSequence() {
    const std::uint32_t n = number<std::uint32_t>();
    need(n);
    std::vector<std::uint8_t> v(bytes_.begin() + static_cast<std::ptrdiff_t>(pos_),
                                bytes_.begin() + static_cast<std::ptrdiff_t>(pos_ + n));
    pos_ += n;
    return v;
  }
  RosHeader header() {
    RosHeader h;
    if (!cdr_) h.seq = number<std::uint32_t>();
    const auto sec = cdr_ ? static_cast<std::int64_t>(number<std::int32_t>()) : static_cast<std::int64_t>(number<std::uint32_t>());
    const auto nsec = number<std::uint32_t>();
    if (nsec >= 1'000'000'000u) fail(fmt::format("header stamp nanoseconds {} out of range", nsec));
    h.stamp_ns = sec * kNsPerSecond + nsec;
    h.frame_id = string();
    return h;
  }
  Eigen::Vector3d vector3() {
    Eigen::Vector3d v;
    for (int i = 0; i < 3; ++i) v[i] = number<double>();
    return v;
  }
  std::array<double, 9> covariance() {
    std::array<double, 9> c{};
    for (auto& x : c) x = number<double>();
    return c;
  }
  // Trailing bytes are allowed (CDR pads to 4), but a ROS 1 message must end exactly.
  void finish() const {
    if (!cdr_ && pos_ != bytes_.size()) fail(fmt::format("{} bytes left over", bytes_.size() - pos_));
  }

 private:
  template <class T>
  static T byteswap(T v) {
    unsigned char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    std::reverse(b, b + sizeof(T));
    std::memcpy(&v, b, sizeof(T));
    return v;
  }
  void align(std::size_t n) {
    if (!cdr_) return;
    const std::size_t rel = pos_ - origin_;
    if (rel % n != 0) pos_ += n - rel % n;
    if (pos_ > bytes_.size()) fail("truncated");
  }
  void need(std::size_t n) const {
    if (n > bytes_.size() - pos_) fail(fmt::format("truncated: {} more bytes needed, {} left", n, bytes_.size() - pos_));
  }
  std::span<const std::uint8_t> bytes_;
  bool cdr_ = false, big_ = false;
  std::size_t origin_ = 0, pos_ = 0;
  const char* what_;
};

class Encoder {
 public:
  explicit Encoder(Serialization s) : cdr_(s == Serialization::cdr) {
    if (cdr_) out_ = {0x00, 0x01, 0x00, 0x00};  // CDR_LE
  }
  template <class T>
  void number(T v) {
    align(sizeof(T));
    const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
    out_.insert(out_.end(), p, p + sizeof(T));
  }
  void string(const std::string& s) {
    number<std::uint32_t>(static_cast<std::uint32_t>(s.size() + (cdr_ ? 1 : 0)));
    out_.insert(out_.end(), s.begin(), s.end());
    if (cdr_) out_.push_back(0);
  }
  void byteSequence(const std::vector<std::uint8_t>& v) {
    number<std::uint32_t>(static_cast<std::uint32_t>(v.size()));
    out_.insert(out_.end(), v.begin(), v.end());
  }
  void header(const RosHeader& h) {
    if (!cdr_) number<std::uint32_t>(h.seq);
    const std::int64_t sec = h.stamp_ns >= 0 ? h.stamp_ns / kNsPerSecond : -((-h.stamp_ns + kNsPerSecond - 1) / kNsPerSecond);
    const auto nsec = static_cast<std::uint32_t>(h.stamp_ns - sec * kNsPerSecond);
    if (cdr_) {
      number<std::int32_t>(static_cast<std::int32_t>(sec));
    } else {
      number<std::uint32_t>(static_cast<std::uint32_t>(sec));
    }
    number<std::uint32_t>(nsec);
    string(h.frame_id);
  }
  void vector3(const Eigen::Vector3d& v) {
    for (int i = 0; i < 3; ++i) number<double>(v[i]);
  }
  void covariance(const std::array<double, 9>& c) {
    for (double x : c) number<double>(x);
  }
  std::vector<std::uint8_t> take() { return std::move(out_); }

 private:
  void align(std::size_t n) {
    if (!cdr_) return;
    const std::size_t rel = out_.size() - 4;
    if (rel % n != 0) out_.resize(out_.size() + n - rel % n, 0);
  }
  bool cdr_;
  std::vector<std::uint8_t> out_;
};

Image8U fromMat(const cv::Mat& gray) {
  Image8U out;
  out.width = gray.cols;
  out.height = gray.rows;
  out.pixels.resize(static_cast<std::size_t>(gray.cols) * gray.rows);
  for (int y = 0; y < gray.rows; ++y)
    std::copy_n(gray.ptr<std::uint8_t>(y), gray.cols, out.pixels.data() + static_cast<std::size_t>(y) * gray.cols);
  return out;
}

}  // namespace

MessageKind messageKind(const std::string& type) {
  if (type == "sensor_msgs/Image" || type == "sensor_msgs/msg/Image") return MessageKind::image;
  if (type == "sensor_msgs/CompressedImage" || type == "sensor_msgs/msg/CompressedImage") return MessageKind::compressed_image;
  if (type == "sensor_msgs/Imu" || type == "sensor_msgs/msg/Imu") return MessageKind::imu;
  return MessageKind::other;
}

RosHeader decodeHeader(std::span<const std::uint8_t> bytes, Serialization s) {
  Decoder d(bytes, s, "message header");
  return d.header();
}

ImageMsg decodeImage(std::span<const std::uint8_t> bytes, Serialization s) {
  Decoder d(bytes, s, "sensor_msgs/Image");
  ImageMsg m;
  m.header = d.header();
  m.height = d.number<std::uint32_t>();
  m.width = d.number<std::uint32_t>();
  m.encoding = d.string();
  m.is_bigendian = d.number<std::uint8_t>();
  m.step = d.number<std::uint32_t>();
  m.data = d.byteSequence();
  d.finish();
  return m;
}

CompressedImageMsg decodeCompressedImage(std::span<const std::uint8_t> bytes, Serialization s) {
  Decoder d(bytes, s, "sensor_msgs/CompressedImage");
  CompressedImageMsg m;
  m.header = d.header();
  m.format = d.string();
  m.data = d.byteSequence();
  d.finish();
  return m;
}

ImuMsg decodeImu(std::span<const std::uint8_t> bytes, Serialization s) {
  Decoder d(bytes, s, "sensor_msgs/Imu");
  ImuMsg m;
  m.header = d.header();
  const double x = d.number<double>(), y = d.number<double>(), z = d.number<double>(), w = d.number<double>();
  m.orientation = Eigen::Quaterniond(w, x, y, z);
  m.orientation_covariance = d.covariance();
  m.angular_velocity = d.vector3();
  m.angular_velocity_covariance = d.covariance();
  m.linear_acceleration = d.vector3();
  m.linear_acceleration_covariance = d.covariance();
  d.finish();
  return m;
}

std::vector<std::uint8_t> encodeImage(const ImageMsg& m, Serialization s) {
  Encoder e(s);
  e.header(m.header);
  e.number<std::uint32_t>(m.height);
  e.number<std::uint32_t>(m.width);
  e.string(m.encoding);
  e.number<std::uint8_t>(m.is_bigendian);
  e.number<std::uint32_t>(m.step);
  e.byteSequence(m.data);
  return e.take();
}

std::vector<std::uint8_t> encodeCompressedImage(const CompressedImageMsg& m, Serialization s) {
  Encoder e(s);
  e.header(m.header);
  e.string(m.format);
  e.byteSequence(m.data);
  return e.take();
}

std::vector<std::uint8_t> encodeImu(const ImuMsg& m, Serialization s) {
  Encoder e(s);
  e.header(m.header);
  e.number<double>(m.orientation.x());
  e.number<double>(m.orientation.y());
  e.number<double>(m.orientation.z());
  e.number<double>(m.orientation.w());
  e.covariance(m.orientation_covariance);
  e.vector3(m.angular_velocity);
  e.covariance(m.angular_velocity_covariance);
  e.vector3(m.linear_acceleration);
  e.covariance(m.linear_acceleration_covariance);
  return e.take();
}

Ros1TypeInfo ros1TypeInfo(MessageKind kind) {
  namespace mt = ros::message_traits;
  switch (kind) {
    case MessageKind::image:
      return {mt::DataType<sensor_msgs::Image>::value(), mt::MD5Sum<sensor_msgs::Image>::value(),
              mt::Definition<sensor_msgs::Image>::value()};
    case MessageKind::compressed_image:
      return {mt::DataType<sensor_msgs::CompressedImage>::value(), mt::MD5Sum<sensor_msgs::CompressedImage>::value(),
              mt::Definition<sensor_msgs::CompressedImage>::value()};
    case MessageKind::imu:
      return {mt::DataType<sensor_msgs::Imu>::value(), mt::MD5Sum<sensor_msgs::Imu>::value(),
              mt::Definition<sensor_msgs::Imu>::value()};
    case MessageKind::other: break;
  }
  throw InputError("no ROS 1 type information for this message kind");
}

std::string ros2TypeName(MessageKind kind) {
  switch (kind) {
    case MessageKind::image: return "sensor_msgs/msg/Image";
    case MessageKind::compressed_image: return "sensor_msgs/msg/CompressedImage";
    case MessageKind::imu: return "sensor_msgs/msg/Imu";
    case MessageKind::other: break;
  }
  throw InputError("no ROS 2 type name for this message kind");
}

Image8U imageToGray(const ImageMsg& m) {
  struct Layout {
    const char* name;
    int type;
    int code;  // cvtColor code, -1 = already grey
  };
  static constexpr Layout kLayouts[] = {
      {"mono8", CV_8UC1, -1},           {"8UC1", CV_8UC1, -1},
      {"mono16", CV_16UC1, -1},         {"16UC1", CV_16UC1, -1},
      {"bgr8", CV_8UC3, cv::COLOR_BGR2GRAY},   {"rgb8", CV_8UC3, cv::COLOR_RGB2GRAY},
      {"bgra8", CV_8UC4, cv::COLOR_BGRA2GRAY}, {"rgba8", CV_8UC4, cv::COLOR_RGBA2GRAY},
  };
  const Layout* layout = nullptr;
  for (const auto& l : kLayouts)
    if (m.encoding == l.name) layout = &l;
  if (layout == nullptr)
    throw InputError(fmt::format("unsupported image encoding '{}' (supported: mono8, mono16, bgr8, rgb8, bgra8, rgba8, "
                                 "8UC1, 16UC1)",
                                 m.encoding));
  if (m.width == 0 || m.height == 0) throw InputError(fmt::format("empty image ({}x{})", m.width, m.height));
  const std::size_t row_bytes = static_cast<std::size_t>(m.width) * CV_ELEM_SIZE(layout->type);
  if (m.step < row_bytes)
    throw InputError(fmt::format("step {} shorter than a row of {} {} pixels ({} bytes)", m.step, m.width, m.encoding, row_bytes));
  if (m.data.size() < static_cast<std::size_t>(m.step) * m.height)
    throw InputError(fmt::format("{} bytes of pixel data for {} rows of step {}", m.data.size(), m.height, m.step));
  const cv::Mat view(static_cast<int>(m.height), static_cast<int>(m.width), layout->type,
                     const_cast<std::uint8_t*>(m.data.data()), m.step);
  cv::Mat gray;
  if (layout->code >= 0) {
    cv::cvtColor(view, gray, layout->code);
  } else if (CV_MAT_DEPTH(layout->type) == CV_16U) {
    cv::Mat host = view;
    if (m.is_bigendian) {
      host = view.clone();
      for (int y = 0; y < host.rows; ++y) {
        auto* p = host.ptr<std::uint16_t>(y);
        for (int x = 0; x < host.cols; ++x) p[x] = static_cast<std::uint16_t>((p[x] >> 8) | (p[x] << 8));
      }
    }
    host.convertTo(gray, CV_8U, 1.0 / 256.0);  // as io::readGrayImage does with 16-bit files
  } else {
    gray = view;
  }
  return fromMat(gray);
}

Image8U compressedToGray(const CompressedImageMsg& m) {
  return decodeGrayImage(m.data.data(), m.data.size(), fmt::format("compressed image (format '{}')", m.format));
}

ImageMsg grayToImage(const Image8U& image, Timestamp stamp_ns, const std::string& frame_id) {
  if (image.channels != 1) throw InputError("grayToImage: expected a 1-channel image");
  ImageMsg m;
  m.header.stamp_ns = stamp_ns;
  m.header.frame_id = frame_id;
  m.height = static_cast<std::uint32_t>(image.height);
  m.width = static_cast<std::uint32_t>(image.width);
  m.encoding = "mono8";
  m.step = m.width;
  m.data = image.pixels;
  return m;
}

}  // namespace dlvins::io::bag
