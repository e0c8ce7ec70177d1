#include "dlvins/io/bag/bag_source.h"

#include <algorithm>
#include <deque>
#include <limits>
#include <map>
#include <queue>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "dlvins/core/error.h"
#include "dlvins/io/bag/ros_messages.h"
#include "dlvins/io/calibration_folder.h"

// GCC 12 reports a false maybe-uninitialized on moving a std::variant<ImuSample, ImageFrame> into
// the priority queue (the vector inside ImageFrame), at -O3 only.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

namespace dlvins::io::bag {
namespace {

// Measurements wait in a stamp-ordered buffer until no topic can still deliver an earlier one
// (every topic's stamps increase). A topic that falls silent would hold everything back: past
// this many buffered measurements the earliest leaves anyway, and a message that later arrives
// with an earlier stamp is counted as going backwards and skipped.
constexpr std::size_t kMaxBuffered = 8192;
constexpr int kMaxLogged = 5;  // per kind of skip

struct PendingImage {
  Timestamp t_ns = 0;
  std::uint64_t index = 0;
  std::shared_ptr<const std::vector<std::uint8_t>> data;
};

class BagSource final : public SensorSource {
 public:
  BagSource(std::unique_ptr<BagReader> bag, const SourceOptions& options) : bag_(std::move(bag)), options_(options) {
    options_.validate();
    if (options_.calibration.empty())
      throw InputError(fmt::format("a {} bag carries no calibration: name a calibration folder (reader.calibration, "
                                   "usually from --dataset-config, e.g. configs/datasets/ntu_viral.yaml)",
                                   bag_->storage()),
                       {bag_->path().string(), 0, "reader.calibration"});
    CalibrationFolder calib =
        readCalibrationFolder(options_.resolve(options_.calibration, "calibration"), options_.max_cameras);
    if (calib.cameras.size() > 2) calib.cameras.resize(2);  // topics name cam0 and cam1
    loadMasks(calib.cameras, options_);
    rig_ = Rig::fromBodyFrame(calib.cameras, calib.imu);
    imu_period_ns_ = rig_.imu.rate_hz > 0.0 ? static_cast<Timestamp>(1e9 / rig_.imu.rate_hz) : 0;

    const std::string* names[] = {&options_.topics.cam0, &options_.topics.cam1};
    for (std::size_t c = 0; c < rig_.cameras.size(); ++c) cams_.push_back(openTopic(*names[c], fmt::format("topics.cam{}", c)));
    imu_ = openTopic(options_.topics.imu, "topics.imu");
    for (const auto& cam : cams_)
      if (cam.kind != MessageKind::image && cam.kind != MessageKind::compressed_image)
        throw InputError(fmt::format("topic '{}' is a {}, not a sensor_msgs/Image or CompressedImage", cam.name, cam.type),
                         {bag_->path().string(), 0, "reader." + cam.field});
    if (imu_.kind != MessageKind::imu)
      throw InputError(fmt::format("topic '{}' is a {}, not a sensor_msgs/Imu", imu_.name, imu_.type),
                       {bag_->path().string(), 0, "reader.topics.imu"});
    const TopicInfo& cam0 = bag_->topics()[cams_[0].topic];
    if (cam0.message_count == 0)
      throw InputError(fmt::format("topic '{}' has no messages", cam0.name), {bag_->path().string(), 0, "reader.topics.cam0"});

    // The window, relative to cam0's first message; the bag is asked for a little more on both
    // sides (header stamps and bag time differ by the transport delay), the stamps decide.
    t_first_ = firstStamp();
    constexpr Timestamp kSlack = 2 * kNsPerSecond;
    const Timestamp begin = options_.start_s > 0.0 ? cam0.first_ns + fromSeconds(options_.start_s) - kSlack : 0;
    const Timestamp end = options_.end_s > 0.0 ? cam0.first_ns + fromSeconds(options_.end_s) + kSlack : 0;
    std::vector<std::size_t> wanted{imu_.topic};
    for (const auto& cam : cams_) wanted.push_back(cam.topic);
    bag_->select(wanted, begin, end);
    if (options_.start_s == 0.0 && options_.end_s == 0.0 && options_.stride == 1) frame_count_ = cam0.message_count;
  }

  ~BagSource() override {
    if (stats_.unpaired + stats_.backwards + stats_.imu_gaps > 0)
      spdlog::warn("{}: {} unpaired images, {} messages with stamps going backwards (skipped), {} IMU gaps (longest {:.3f} s)",
                   bag_->path().string(), stats_.unpaired, stats_.backwards, stats_.imu_gaps,
                   toSeconds(stats_.longest_imu_gap_ns));
  }

  std::string name() const override { return bag_->storage() == "rosbag1" ? "rosbag1" : "rosbag2"; }
  const Rig& rig() const override { return rig_; }
  std::size_t frameCount() const override { return frame_count_; }
  std::map<std::string, double> counters() const override {
    return {{"images", static_cast<double>(stats_.images)},
            {"imu", static_cast<double>(stats_.imu)},
            {"frames", static_cast<double>(stats_.frames)},
            {"unpaired_images", static_cast<double>(stats_.unpaired)},
            {"backwards_stamps", static_cast<double>(stats_.backwards)},
            {"imu_gaps", static_cast<double>(stats_.imu_gaps)},
            {"longest_imu_gap_s", toSeconds(stats_.longest_imu_gap_ns)}};
  }
  const BagSourceStats& stats() const { return stats_; }

  // IMU samples cover the frames as in the folder readers: from the last sample before the first
  // frame to the first sample at or after the last frame.
  std::optional<Measurement> next() override {
    for (;;) {
      if (!out_.empty() && (ended_ || safe(out_.top()))) {
        Item item = out_.top();
        out_.pop();
        if (item.order == 0 && ended_ && frames_left_ == 0 && imu_after_last_) continue;
        emitted_until_ = item.t_ns;
        if (auto* frame = std::get_if<ImageFrame>(&item.m)) {
          frame->seq = stats_.frames++;
          --frames_left_;
          last_frame_t_ = item.t_ns;
          imu_after_last_ = false;
        } else if (frames_left_ == 0 && stats_.frames > 0 && item.t_ns >= last_frame_t_) {
          imu_after_last_ = true;  // the one sample after the last frame (so far)
        }
        return std::move(item.m);
      }
      if (ended_) return std::nullopt;
      pump();
    }
  }

 private:
  struct Topic {
    std::string name, type, field;
    std::size_t topic = 0;
    MessageKind kind = MessageKind::other;
    Serialization serialization = Serialization::ros1;
    Timestamp watermark = std::numeric_limits<Timestamp>::min();  // latest stamp accepted
    bool has_watermark = false;
  };
  struct Item {
    Timestamp t_ns;
    int order;  // IMU (0) before a frame (1) of the same stamp
    std::uint64_t seq;
    Measurement m;
  };
  struct Later {
    bool operator()(const Item& a, const Item& b) const {
      if (a.t_ns != b.t_ns) return a.t_ns > b.t_ns;
      if (a.order != b.order) return a.order > b.order;
      return a.seq > b.seq;
    }
  };

  Topic openTopic(const std::string& name, const std::string& field) {
    Topic t;
    t.name = name;
    t.field = field;
    try {
      t.topic = bag_->topicIndex(name);
    } catch (const InputError& e) {
      throw InputError(e.detail(), {bag_->path().string(), 0, "reader." + field});
    }
    const TopicInfo& info = bag_->topics()[t.topic];
    t.type = info.type;
    t.kind = messageKind(info.type);
    t.serialization = info.serialization;
    return t;
  }

  [[noreturn]] void fail(const Topic& t, std::uint64_t index, const std::string& why) const {
    throw InputError(fmt::format("message {}: {}", index, why), {bag_->path().string(), 0, t.name});
  }

  // Whether no topic can still deliver a measurement that sorts before `item`.
  bool safe(const Item& item) const {
    if (out_.size() + pending0_.size() + pending1_.size() > kMaxBuffered) return true;
    if (!imu_ended_ && (!imu_.has_watermark || imu_.watermark < item.t_ns)) return false;
    // Frames leave cam0's pending list in stamp order; a later frame has at least that stamp.
    if (!pending0_.empty() && pending0_.front().t_ns + options_.time_offset_ns < item.t_ns) return false;
    if (pending0_.empty() && !cams_ended_ && item.order == 0 &&
        (!cams_[0].has_watermark || cams_[0].watermark + options_.time_offset_ns < item.t_ns))
      return false;
    return true;
  }

  // Reads one message (or notes the end) and files it.
  void pump() {
    std::optional<BagMessage> msg = bag_->next();
    if (!msg) {
      imu_ended_ = cams_ended_ = true;
      pairFrames(true);
      ended_ = true;
      return;
    }
    Topic* topic = nullptr;
    if (msg->topic == imu_.topic) topic = &imu_;
    for (auto& cam : cams_)
      if (msg->topic == cam.topic) topic = &cam;
    if (topic == nullptr) return;  // a topic the reader was not asked for
    Timestamp t = msg->receive_ns;
    if (options_.stamp == "header") {
      try {
        t = decodeHeader(msg->data, topic->serialization).stamp_ns;
      } catch (const InputError& e) {
        fail(*topic, msg->index, e.detail());
      }
    }
    const Timestamp emitted_t = topic == &imu_ ? t : t + options_.time_offset_ns;
    // cam1 images only pair with cam0's: the pairing decides what is too late for them.
    const bool pairs_only = cams_.size() > 1 && topic == &cams_[1];
    if ((topic->has_watermark && t <= topic->watermark) || (!pairs_only && emitted_t < emitted_until_)) {
      if (stats_.backwards++ < kMaxLogged)
        spdlog::warn("{}: topic {} message {}: stamp {} not after the previous {} (skipped)", bag_->path().string(),
                     topic->name, msg->index, formatSeconds(t), formatSeconds(topic->watermark));
      return;
    }
    if (topic == &imu_) {
      ++stats_.imu;
      addImu(*msg, t);
    } else {
      ++stats_.images;
      if (!inWindow(t)) {
        topic->watermark = t;
        topic->has_watermark = true;
        return;
      }
      auto& pending = topic == &cams_[0] ? pending0_ : pending1_;
      pending.push_back({t, msg->index, std::make_shared<const std::vector<std::uint8_t>>(std::move(msg->data))});
    }
    topic->watermark = t;
    topic->has_watermark = true;
    pairFrames(false);
  }

  // The stamp of cam0's first message: the origin of start_s / end_s, as in the folder readers.
  Timestamp firstStamp() {
    const TopicInfo& cam0 = bag_->topics()[cams_[0].topic];
    if (options_.stamp == "receive" || (options_.start_s == 0.0 && options_.end_s == 0.0)) return cam0.first_ns;
    bag_->select({cams_[0].topic}, 0, 0);
    const std::optional<BagMessage> first = bag_->next();
    if (!first) fail(cams_[0], 0, "no message");
    try {
      return decodeHeader(first->data, cams_[0].serialization).stamp_ns;
    } catch (const InputError& e) {
      fail(cams_[0], first->index, e.detail());
    }
  }

  bool inWindow(Timestamp t) const {
    if (options_.start_s > 0.0 && t < t_first_ + fromSeconds(options_.start_s)) return false;
    if (options_.end_s > 0.0 && t > t_first_ + fromSeconds(options_.end_s)) return false;
    return true;
  }

  void addImu(const BagMessage& msg, Timestamp t) {
    ImuMsg m;
    try {
      m = decodeImu(msg.data, imu_.serialization);
    } catch (const InputError& e) {
      fail(imu_, msg.index, e.detail());
    }
    if (!m.angular_velocity.allFinite() || !m.linear_acceleration.allFinite()) {
      if (stats_.backwards++ < kMaxLogged)
        spdlog::warn("{}: topic {} message {}: non-finite IMU values (skipped)", bag_->path().string(), imu_.name, msg.index);
      return;
    }
    if (imu_.has_watermark && imu_period_ns_ > 0) {
      const Timestamp gap = t - imu_.watermark;
      if (gap * 2 > imu_period_ns_ * 5) {
        stats_.longest_imu_gap_ns = std::max(stats_.longest_imu_gap_ns, gap);
        if (stats_.imu_gaps++ < kMaxLogged)
          spdlog::warn("{}: topic {} message {}: IMU gap of {:.4f} s ({:.1f} periods at {} Hz)", bag_->path().string(),
                       imu_.name, msg.index, toSeconds(gap), static_cast<double>(gap) / static_cast<double>(imu_period_ns_),
                       rig_.imu.rate_hz);
      }
    }
    ImuSample s;
    s.t_ns = t;
    s.gyr = m.angular_velocity;
    s.acc = m.linear_acceleration;
    if (!first_frame_queued_) {
      before_first_frame_.push_back(s);  // until the first frame's stamp is known
      if (before_first_frame_.size() > kMaxBuffered)  // no image for a long time: keep the recent half
        before_first_frame_.erase(before_first_frame_.begin(), before_first_frame_.begin() + kMaxBuffered / 2);
      return;
    }
    out_.push({t, 0, seq_++, s});
  }

  // The first frame is known: of the samples before it only the last one is kept.
  void queueFirstFrame(Timestamp t) {
    first_frame_queued_ = true;
    std::size_t first = 0;
    for (std::size_t i = 0; i < before_first_frame_.size(); ++i)
      if (before_first_frame_[i].t_ns < t) first = i;
    for (std::size_t i = first; i < before_first_frame_.size(); ++i)
      out_.push({before_first_frame_[i].t_ns, 0, seq_++, before_first_frame_[i]});
    before_first_frame_.clear();
  }

  LazyImage lazyImage(std::size_t c, const PendingImage& p) const {
    const Topic& topic = cams_[c];
    const std::string label = fmt::format("{}:{}#{}", bag_->path().string(), topic.name, p.index);
    const auto model = rig_.cameras[c].model;
    return LazyImage(label, [file = bag_->path().string(), topic = topic.name, kind = topic.kind,
                             serialization = topic.serialization, data = p.data, index = p.index, model]() {
      Image8U image;
      try {
        image = kind == MessageKind::image ? imageToGray(decodeImage(*data, serialization))
                                           : compressedToGray(decodeCompressedImage(*data, serialization));
      } catch (const InputError& e) {
        throw InputError(fmt::format("message {}: {}", index, e.detail()), {file, 0, topic});
      }
      if (image.width != model->width() || image.height != model->height())
        throw InputError(fmt::format("message {}: image is {}x{}, the calibration says {}x{}", index, image.width,
                                     image.height, model->width(), model->height()),
                         {file, 0, topic});
      return image;
    });
  }

  // Pairs cam0 images with cam1 images (nearest stamp within the tolerance) once cam1 can no
  // longer deliver a better partner; frames go to the output buffer.
  void pairFrames(bool at_end) {
    while (!pending0_.empty()) {
      const PendingImage& left = pending0_.front();
      ImageFrame frame;
      frame.t_ns = left.t_ns + options_.time_offset_ns;
      frame.images.push_back(lazyImage(0, left));
      if (cams_.size() > 1) {
        const Timestamp tol = options_.sync_tolerance_ns;
        if (!at_end && (!cams_[1].has_watermark || cams_[1].watermark < left.t_ns + tol)) return;
        // cam1 images too early for this (and so for every later) cam0 image have no partner.
        while (!pending1_.empty() && pending1_.front().t_ns < left.t_ns - tol) {
          pending1_.pop_front();
          ++stats_.unpaired;
        }
        auto best = pending1_.end();
        for (auto it = pending1_.begin(); it != pending1_.end() && it->t_ns <= left.t_ns + tol; ++it)
          if (best == pending1_.end() || std::llabs(it->t_ns - left.t_ns) < std::llabs(best->t_ns - left.t_ns)) best = it;
        if (best == pending1_.end()) {
          // Emitted with cam0 alone: the run decides what to do with it (faults.stereo_partner).
          ++stats_.unpaired;
        } else {
          frame.images.push_back(lazyImage(1, *best));
          stats_.unpaired += static_cast<std::uint64_t>(best - pending1_.begin());  // skipped over
          pending1_.erase(pending1_.begin(), best + 1);
        }
      }
      pending0_.pop_front();
      if (frames_seen_++ % static_cast<std::uint64_t>(options_.stride) == 0) {
        if (!first_frame_queued_) queueFirstFrame(frame.t_ns);
        ++frames_left_;
        out_.push({frame.t_ns, 1, seq_++, std::move(frame)});
      }
    }
    if (at_end) {
      stats_.unpaired += pending1_.size();
      pending1_.clear();
    }
  }

  std::unique_ptr<BagReader> bag_;
  SourceOptions options_;
  Rig rig_;
  std::vector<Topic> cams_;
  Topic imu_;
  Timestamp imu_period_ns_ = 0;
  Timestamp t_first_ = 0;
  std::size_t frame_count_ = 0;
  std::deque<PendingImage> pending0_, pending1_;
  std::priority_queue<Item, std::vector<Item>, Later> out_;
  Timestamp emitted_until_ = std::numeric_limits<Timestamp>::min();
  std::uint64_t seq_ = 0, frames_seen_ = 0;
  bool imu_ended_ = false, cams_ended_ = false, ended_ = false;
  std::vector<ImuSample> before_first_frame_;
  bool first_frame_queued_ = false, imu_after_last_ = false;
  std::uint64_t frames_left_ = 0;  // frames queued, not yet emitted
  Timestamp last_frame_t_ = 0;
  BagSourceStats stats_;
};

}  // namespace

std::unique_ptr<SensorSource> makeBagSource(std::unique_ptr<BagReader> bag, const SourceOptions& options) {
  return std::make_unique<BagSource>(std::move(bag), options);
}

const BagSourceStats* bagSourceStats(const SensorSource& source) {
  const auto* bag = dynamic_cast<const BagSource*>(&source);
  return bag ? &bag->stats() : nullptr;
}

void registerBagSources() {
  auto& registry = sourceRegistry();
  if (registry.has("rosbag1")) return;
  registry.add(
      "rosbag1",
      {[](const std::filesystem::path& p, const SourceOptions& o) { return makeBagSource(openRosbag1(p), o); },
       &looksLikeRosbag1},
      "ROS 1 bag (.bag; topics, stamps and calibration from the dataset config: reader.topics.*, reader.calibration)");
  registry.add(
      "rosbag2",
      {[](const std::filesystem::path& p, const SourceOptions& o) { return makeBagSource(openRosbag2(p), o); },
       &looksLikeRosbag2},
      "ROS 2 bag (folder with metadata.yaml, or a .db3 / .mcap file; sqlite3 or MCAP storage)");
}

}  // namespace dlvins::io::bag
