#include "support/clip_bag.h"

#include <rosbag/bag.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>

#include <fstream>
#include <iterator>
#include <sstream>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>

namespace dlvins::testing {
namespace fs = std::filesystem;

std::uint64_t fnv1a(const std::uint8_t* data, std::size_t size) {
  std::uint64_t h = 1469598103934665603ull;
  for (std::size_t i = 0; i < size; ++i) h = (h ^ data[i]) * 1099511628211ull;
  return h;
}

namespace {

struct Row {
  std::int64_t t = 0;
  std::vector<std::string> cells;
};

std::vector<Row> readCsv(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path.string());
  std::vector<Row> rows;
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    Row row;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) row.cells.push_back(cell);
    row.t = std::stoll(row.cells.at(0));
    rows.push_back(std::move(row));
  }
  return rows;
}

std::vector<std::uint8_t> readFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path.string());
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

ros::Time rosTime(std::int64_t t_ns) {
  ros::Time t;
  t.fromNSec(std::uint64_t(t_ns));
  return t;
}

template <class M>
void put(rosbag::Bag& bag, ClipBag& out, const std::string& topic, std::int64_t t_ns, const M& msg, bool keep) {
  bag.write(topic, rosTime(t_ns), msg);
  ClipBagMessage m;
  m.topic = topic;
  m.t_ns = t_ns;
  std::vector<std::uint8_t> bytes(ros::serialization::serializationLength(msg));
  ros::serialization::OStream stream(bytes.data(), std::uint32_t(bytes.size()));
  ros::serialization::serialize(stream, msg);
  m.size = bytes.size();
  m.hash = fnv1a(bytes.data(), bytes.size());
  if (keep) m.bytes = std::move(bytes);
  out.messages.push_back(std::move(m));
}

}  // namespace

ClipBag writeClipBag(const fs::path& mav0, const fs::path& bag_path, const ClipBagOptions& options) {
  const std::vector<Row> cam0 = readCsv(mav0 / "cam0" / "data.csv");
  const std::vector<Row> cam1 = readCsv(mav0 / "cam1" / "data.csv");
  const std::vector<Row> imu = readCsv(mav0 / "imu0" / "data.csv");
  if (cam0.size() != cam1.size()) throw std::runtime_error("cam0 and cam1 have different frame counts");
  const std::size_t first = std::min(options.first_frame, cam0.size());
  const std::size_t last = options.frames == 0 ? cam0.size() : std::min(cam0.size(), first + options.frames);
  if (first >= last) throw std::runtime_error("no frames selected from " + mav0.string());

  rosbag::Bag bag(bag_path.string(), rosbag::bagmode::Write);
  if (options.compression == "lz4")
    bag.setCompression(rosbag::compression::LZ4);
  else if (options.compression == "bz2")
    bag.setCompression(rosbag::compression::BZ2);
  else if (options.compression != "none")
    throw std::runtime_error("unknown compression " + options.compression);
  bag.setChunkThreshold(options.chunk_bytes);

  ClipBag out;
  out.path = bag_path;
  const auto image = [&](const fs::path& file, const std::string& frame_id, std::uint32_t seq, std::int64_t t_ns,
                         const std::string& topic) {
    if (options.images == "raw") {
      const cv::Mat grey = cv::imread(file.string(), cv::IMREAD_UNCHANGED);
      if (grey.empty() || grey.type() != CV_8UC1) throw std::runtime_error("not a mono8 PNG: " + file.string());
      sensor_msgs::Image msg;
      msg.header.seq = seq;
      msg.header.stamp = rosTime(t_ns);
      msg.header.frame_id = frame_id;
      msg.height = std::uint32_t(grey.rows);
      msg.width = std::uint32_t(grey.cols);
      msg.encoding = "mono8";
      msg.is_bigendian = 0;
      msg.step = std::uint32_t(grey.cols);
      msg.data.resize(std::size_t(grey.rows) * std::size_t(grey.cols));
      for (int y = 0; y < grey.rows; ++y)
        std::copy(grey.ptr<std::uint8_t>(y), grey.ptr<std::uint8_t>(y) + grey.cols, msg.data.begin() + y * grey.cols);
      put(bag, out, topic, t_ns, msg, options.keep_bytes);
    } else {
      sensor_msgs::CompressedImage msg;
      msg.header.seq = seq;
      msg.header.stamp = rosTime(t_ns);
      msg.header.frame_id = frame_id;
      if (options.images == "png") {
        msg.format = "png";
        msg.data = readFile(file);
      } else if (options.images == "jpeg") {
        const cv::Mat grey = cv::imread(file.string(), cv::IMREAD_UNCHANGED);
        if (grey.empty()) throw std::runtime_error("cannot read " + file.string());
        msg.format = "jpeg";
        cv::imencode(".jpg", grey, msg.data, {cv::IMWRITE_JPEG_QUALITY, 95});
      } else {
        throw std::runtime_error("unknown image kind " + options.images);
      }
      put(bag, out, topic, t_ns, msg, options.keep_bytes);
    }
  };

  const std::int64_t imu_from = cam0[first].t - 50000000;
  std::size_t imu_next = 0;
  while (imu_next < imu.size() && imu[imu_next].t < imu_from) ++imu_next;
  std::uint32_t imu_seq = 0;
  for (std::size_t k = 0; k < std::max<std::size_t>(options.repeat, 1); ++k) {
    const std::int64_t shift = std::int64_t(k) * options.repeat_period_ns;
    std::size_t imu_i = imu_next;
    for (std::size_t i = first; i < last; ++i) {
      const std::int64_t t = cam0[i].t + shift;
      for (; options.imu && imu_i < imu.size() && imu[imu_i].t <= cam0[i].t; ++imu_i) {
        const Row& r = imu[imu_i];
        sensor_msgs::Imu msg;
        msg.header.seq = imu_seq++;
        msg.header.stamp = rosTime(r.t + shift);
        msg.header.frame_id = "imu0";
        msg.orientation_covariance[0] = -1.0;  // no orientation estimate (ROS convention)
        msg.angular_velocity.x = std::stod(r.cells.at(1));
        msg.angular_velocity.y = std::stod(r.cells.at(2));
        msg.angular_velocity.z = std::stod(r.cells.at(3));
        msg.linear_acceleration.x = std::stod(r.cells.at(4));
        msg.linear_acceleration.y = std::stod(r.cells.at(5));
        msg.linear_acceleration.z = std::stod(r.cells.at(6));
        put(bag, out, options.imu_topic, r.t + shift, msg, options.keep_bytes);
      }
      if (cam1[i].t != cam0[i].t) throw std::runtime_error("cam0 and cam1 stamps differ");
      const auto seq = std::uint32_t(i + k * cam0.size());
      image(mav0 / "cam0" / "data" / cam0[i].cells.at(1), "cam0", seq, t, options.cam0_topic);
      image(mav0 / "cam1" / "data" / cam1[i].cells.at(1), "cam1", seq, t, options.cam1_topic);
    }
  }
  bag.close();
  out.bytes = fs::file_size(bag_path);
  return out;
}

}  // namespace dlvins::testing
