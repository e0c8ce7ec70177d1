#include "dlvins/io/bag/bag_convert.h"

#include <fstream>
#include <map>

#include <fmt/format.h>

#include "dlvins/core/atomic_write.h"
#include "dlvins/core/error.h"
#include "dlvins/io/bag/ros_messages.h"
#include "dlvins/io/euroc/euroc_reader.h"
#include "dlvins/io/image_io.h"

namespace dlvins::io::bag {
namespace fs = std::filesystem;

BagSummary summarizeBag(const BagReader& bag) {
  BagSummary s;
  s.path = bag.path().string();
  s.storage = bag.storage();
  bool any = false;
  for (const auto& t : bag.topics()) {
    TopicSummary ts{t.name, t.type, t.message_count, 0.0, t.first_ns, t.last_ns};
    if (t.message_count > 1 && t.last_ns > t.first_ns)
      ts.rate_hz = static_cast<double>(t.message_count - 1) / toSeconds(t.last_ns - t.first_ns);
    if (t.message_count > 0) {
      s.start_ns = any ? std::min(s.start_ns, t.first_ns) : t.first_ns;
      s.end_ns = any ? std::max(s.end_ns, t.last_ns) : t.last_ns;
      any = true;
    }
    s.messages += t.message_count;
    s.topics.push_back(ts);
  }
  return s;
}

std::string formatBagSummary(const BagSummary& s) {
  std::string out = fmt::format("path:     {}\nstorage:  {}\nduration: {:.3f} s\nstart:    {}\nend:      {}\nmessages: {}\n",
                                s.path, s.storage, toSeconds(s.end_ns - s.start_ns), formatSeconds(s.start_ns),
                                formatSeconds(s.end_ns), s.messages);
  std::size_t name_w = 5, type_w = 4;
  for (const auto& t : s.topics) {
    name_w = std::max(name_w, t.name.size());
    type_w = std::max(type_w, t.type.size());
  }
  out += fmt::format("topics:\n  {:<{}}  {:<{}}  {:>9}  {:>9}  {:>21}  {:>21}\n", "topic", name_w, "type", type_w,
                     "messages", "rate [Hz]", "first [s]", "last [s]");
  for (const auto& t : s.topics)
    out += fmt::format("  {:<{}}  {:<{}}  {:>9}  {:>9.2f}  {:>21}  {:>21}\n", t.name, name_w, t.type, type_w, t.messages,
                       t.rate_hz, t.messages ? formatSeconds(t.first_ns) : "-", t.messages ? formatSeconds(t.last_ns) : "-");
  return out;
}

namespace {

void requireEmptyOutput(const fs::path& out) {
  if (fs::exists(out) && (!fs::is_directory(out) || !fs::is_empty(out)))
    throw InputError("exists and is not an empty folder; refusing to write into it", {out.string(), 0, "--out"});
}

// Copies the calibration folder's yaml files (camN/sensor.yaml, imu0/sensor.yaml) as they are.
void copyCalibration(const SourceOptions& options, const fs::path& mav0, std::size_t cameras) {
  if (options.calibration.empty()) return;
  fs::path dir = options.resolve(options.calibration, "calibration");
  if (fs::is_directory(dir / "mav0")) dir /= "mav0";
  for (std::size_t c = 0; c < cameras; ++c) {
    const fs::path from = dir / fmt::format("cam{}", c) / "sensor.yaml";
    if (!fs::exists(from)) throw InputError("calibration file not found", {from.string(), 0, "reader.calibration"});
    fs::copy_file(from, mav0 / fmt::format("cam{}", c) / "sensor.yaml", fs::copy_options::overwrite_existing);
  }
  const fs::path imu = dir / "imu0" / "sensor.yaml";
  if (!fs::exists(imu)) throw InputError("calibration file not found", {imu.string(), 0, "reader.calibration"});
  fs::copy_file(imu, mav0 / "imu0" / "sensor.yaml", fs::copy_options::overwrite_existing);
}

}  // namespace

ConvertStats bagToEuroc(BagReader& bag, const SourceOptions& options, const fs::path& out) {
  requireEmptyOutput(out);
  const fs::path mav0 = out / "mav0";
  struct Cam {
    std::size_t topic;
    std::string name;
    Serialization serialization;
    MessageKind kind;
    std::string csv;
    Timestamp last = std::numeric_limits<Timestamp>::min();
  };
  std::vector<Cam> cams;
  const std::string* names[] = {&options.topics.cam0, &options.topics.cam1};
  const auto field_error = [&](const InputError& e, const std::string& field) {
    return InputError(e.detail(), {bag.path().string(), 0, "reader." + field});
  };
  for (std::size_t c = 0; c < 2; ++c) {
    if (c == 1) {  // cam1 only when the bag has it
      bool has = false;
      for (const auto& t : bag.topics()) has = has || t.name == *names[1];
      if (!has) break;
    }
    std::size_t index = 0;
    try {
      index = bag.topicIndex(*names[c]);
    } catch (const InputError& e) {
      throw field_error(e, fmt::format("topics.cam{}", c));
    }
    const TopicInfo& t = bag.topics()[index];
    const MessageKind kind = messageKind(t.type);
    if (kind != MessageKind::image && kind != MessageKind::compressed_image)
      throw InputError(fmt::format("topic '{}' is a {}, not an image", t.name, t.type),
                       {bag.path().string(), 0, fmt::format("reader.topics.cam{}", c)});
    cams.push_back({index, fmt::format("cam{}", c), t.serialization, kind, std::string(), std::numeric_limits<Timestamp>::min()});
  }
  std::size_t imu_topic = 0;
  try {
    imu_topic = bag.topicIndex(options.topics.imu);
  } catch (const InputError& e) {
    throw field_error(e, "topics.imu");
  }
  const TopicInfo& imu_info = bag.topics()[imu_topic];
  if (messageKind(imu_info.type) != MessageKind::imu)
    throw InputError(fmt::format("topic '{}' is a {}, not a sensor_msgs/Imu", imu_info.name, imu_info.type),
                     {bag.path().string(), 0, "reader.topics.imu"});

  for (const auto& cam : cams) fs::create_directories(mav0 / cam.name / "data");
  fs::create_directories(mav0 / "imu0");
  std::vector<ImuSample> imu;
  for (auto& cam : cams) fmt::format_to(std::back_inserter(cam.csv), "#timestamp [ns],filename\n");
  Timestamp imu_last = std::numeric_limits<Timestamp>::min();

  std::vector<std::size_t> wanted{imu_topic};
  for (const auto& cam : cams) wanted.push_back(cam.topic);
  bag.select(wanted, 0, 0);
  ConvertStats stats;
  while (auto msg = bag.next()) {
    const TopicInfo& topic = bag.topics()[msg->topic];
    const auto fail = [&](const std::string& why) {
      return InputError(fmt::format("message {}: {}", msg->index, why), {bag.path().string(), 0, topic.name});
    };
    try {
      if (msg->topic == imu_topic) {
        const ImuMsg m = decodeImu(msg->data, topic.serialization);
        const Timestamp t = options.stamp == "header" ? m.header.stamp_ns : msg->receive_ns;
        if (t <= imu_last) {  // EuRoC rows must increase
          ++stats.skipped;
          continue;
        }
        imu_last = t;
        imu.push_back({t, m.angular_velocity, m.linear_acceleration});
        ++stats.imu;
        continue;
      }
      for (auto& cam : cams) {
        if (msg->topic != cam.topic) continue;
        Image8U image;
        Timestamp t = msg->receive_ns;
        if (cam.kind == MessageKind::image) {
          const ImageMsg m = decodeImage(msg->data, cam.serialization);
          if (options.stamp == "header") t = m.header.stamp_ns;
          image = imageToGray(m);
        } else {
          const CompressedImageMsg m = decodeCompressedImage(msg->data, cam.serialization);
          if (options.stamp == "header") t = m.header.stamp_ns;
          image = compressedToGray(m);
        }
        if (t <= cam.last) {
          ++stats.skipped;
          break;
        }
        cam.last = t;
        const std::string file = fmt::format("{}.png", t);
        writePng(image, mav0 / cam.name / "data" / file);
        fmt::format_to(std::back_inserter(cam.csv), "{},{}\n", t, file);
        ++stats.images;
      }
    } catch (const InputError& e) {
      if (!e.where().file.empty()) throw;
      throw fail(e.detail());
    }
  }
  for (const auto& cam : cams) writeFileAtomically(mav0 / cam.name / "data.csv", cam.csv);
  writeEurocImuCsv(imu, mav0 / "imu0" / "data.csv");
  copyCalibration(options, mav0, cams.size());
  return stats;
}

ConvertStats eurocToBag(const fs::path& dataset, const SourceOptions& options, const fs::path& out,
                        const EurocToBagOptions& bag_options) {
  const fs::path mav0 = fs::is_directory(dataset / "mav0") ? dataset / "mav0" : dataset;
  if (!fs::is_directory(mav0 / "cam0")) throw InputError("not an EuRoC/ASL folder: no mav0/cam0", {dataset.string(), 0, "--in"});
  if (bag_options.images != "raw" && bag_options.images != "png")
    throw InputError(fmt::format("unknown image form '{}' (raw, png)", bag_options.images), {"", 0, "--images"});
  const bool ros1 = bag_options.writer.storage == "rosbag1";
  const Serialization ser = ros1 ? Serialization::ros1 : Serialization::cdr;
  const MessageKind image_kind = bag_options.images == "raw" ? MessageKind::image : MessageKind::compressed_image;
  const auto type_of = [&](MessageKind k) { return ros1 ? ros1TypeInfo(k).type : ros2TypeName(k); };
  const auto definition_of = [&](MessageKind k) { return ros1 ? ros1TypeInfo(k).definition : std::string(); };

  // File lists and IMU rows are read up front; images one at a time while writing.
  struct Row {
    Timestamp t;
    int source;  // camera index, or -1 for IMU
    std::size_t index;
  };
  std::vector<EurocImageList> cams;
  const std::string* names[] = {&options.topics.cam0, &options.topics.cam1};
  for (std::size_t c = 0; c < 2 && fs::is_directory(mav0 / fmt::format("cam{}", c)); ++c)
    cams.push_back(readEurocImageList(mav0 / fmt::format("cam{}", c)));
  const std::vector<ImuSample> imu = readEurocImuCsv(mav0 / "imu0" / "data.csv");
  std::vector<Row> rows;
  for (std::size_t c = 0; c < cams.size(); ++c)
    for (std::size_t i = 0; i < cams[c].stamps.size(); ++i) rows.push_back({cams[c].stamps[i], static_cast<int>(c), i});
  for (std::size_t i = 0; i < imu.size(); ++i) rows.push_back({imu[i].t_ns, -1, i});
  // Time order; an IMU row stamped like an image first, then cameras in order (a stable merge).
  std::stable_sort(rows.begin(), rows.end(), [](const Row& a, const Row& b) {
    if (a.t != b.t) return a.t < b.t;
    return a.source < b.source;
  });

  const auto writer = createBag(out, bag_options.writer);
  std::vector<std::size_t> cam_topics;
  for (std::size_t c = 0; c < cams.size(); ++c)
    cam_topics.push_back(writer->addTopic(*names[c], type_of(image_kind), definition_of(image_kind)));
  const std::size_t imu_topic = writer->addTopic(options.topics.imu, type_of(MessageKind::imu), definition_of(MessageKind::imu));
  ConvertStats stats;
  std::uint32_t seq = 0;
  for (const Row& r : rows) {
    if (r.source < 0) {
      ImuMsg m;
      m.header = {seq++, r.t, "imu0"};
      m.angular_velocity = imu[r.index].gyr;
      m.linear_acceleration = imu[r.index].acc;
      writer->write(imu_topic, r.t, encodeImu(m, ser));
      ++stats.imu;
      continue;
    }
    const auto c = static_cast<std::size_t>(r.source);
    const fs::path& file = cams[c].files[r.index];
    const std::string frame_id = fmt::format("cam{}", c);
    if (image_kind == MessageKind::image) {
      writer->write(cam_topics[c], r.t, encodeImage(grayToImage(readGrayImage(file), r.t, frame_id), ser));
    } else {
      std::ifstream in(file, std::ios::binary);
      if (!in) throw InputError("image file not found", {file.string(), 0, ""});
      CompressedImageMsg m;
      m.header = {seq, r.t, frame_id};
      m.format = file.extension() == ".png" ? "png" : "jpeg";
      m.data.assign(std::istreambuf_iterator<char>(in), {});
      writer->write(cam_topics[c], r.t, encodeCompressedImage(m, ser));
    }
    ++seq;
    ++stats.images;
  }
  writer->close();
  return stats;
}

}  // namespace dlvins::io::bag
