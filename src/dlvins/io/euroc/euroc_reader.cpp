#include "dlvins/io/euroc/euroc_reader.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "dlvins/camera/camera_yaml.h"
#include "dlvins/config/yaml_file.h"
#include "dlvins/core/atomic_write.h"
#include "dlvins/io/calibration_folder.h"
#include "dlvins/core/error.h"
#include "dlvins/io/image_io.h"
#include "dlvins/io/text_table.h"
#include "dlvins/io/trajectory_io.h"

namespace dlvins::io {
namespace fs = std::filesystem;

EurocImageList readEurocImageList(const fs::path& cam_dir) {
  const fs::path csv = cam_dir / "data.csv";
  const TextTable table = readTextTable(csv, Delimiter::Comma);
  if (table.rows.empty()) throw InputError("no images listed", {csv.string(), 0, ""});
  EurocImageList list;
  for (const auto& row : table.rows) {
    table.requireColumns(row, 2, "timestamp [ns],filename");
    list.stamps.push_back(table.nanoseconds(row, 0, "timestamp"));
    const fs::path file = cam_dir / "data" / row.fields[1];
    if (!fs::exists(file))
      throw InputError(fmt::format("image file {} does not exist", file.string()), table.at(row, "filename"));
    list.files.push_back(file);
  }
  requireIncreasing(table, list.stamps, "timestamp");
  return list;
}

std::vector<ImuSample> readEurocImuCsv(const fs::path& csv, bool file_order) {
  const TextTable table = readTextTable(csv, Delimiter::Comma);
  if (table.rows.empty()) throw InputError("no IMU samples", {table.file, 0, ""});
  std::vector<Timestamp> stamps;
  std::vector<ImuSample> samples;
  samples.reserve(table.rows.size());
  for (const auto& row : table.rows) {
    table.requireColumns(row, 7, "timestamp [ns], w_x, w_y, w_z, a_x, a_y, a_z");
    ImuSample s;
    s.t_ns = table.nanoseconds(row, 0, "timestamp");
    s.gyr = {table.number(row, 1, "w_RS_S_x"), table.number(row, 2, "w_RS_S_y"), table.number(row, 3, "w_RS_S_z")};
    s.acc = {table.number(row, 4, "a_RS_S_x"), table.number(row, 5, "a_RS_S_y"), table.number(row, 6, "a_RS_S_z")};
    stamps.push_back(s.t_ns);
    samples.push_back(s);
  }
  if (!file_order) requireIncreasing(table, stamps, "timestamp");
  return samples;
}

void writeEurocImuCsv(const std::vector<ImuSample>& samples, const fs::path& path) {
  fmt::memory_buffer b;
  fmt::format_to(std::back_inserter(b),
                 "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
                 "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n");
  for (const auto& s : samples)
    fmt::format_to(std::back_inserter(b), "{},{},{},{},{},{},{}\n", s.t_ns, s.gyr.x(), s.gyr.y(), s.gyr.z(), s.acc.x(),
                   s.acc.y(), s.acc.z());
  writeFileAtomically(path, std::string_view(b.data(), b.size()));
}

EurocReader::EurocReader(const fs::path& dataset, EurocReaderOptions options) {
  options.validate();
  if (!fs::is_directory(dataset)) throw InputError("dataset folder not found", {dataset.string(), 0, ""});
  mav0_ = fs::is_directory(dataset / "mav0") ? dataset / "mav0" : dataset;
  if (!fs::is_directory(mav0_ / "cam0"))
    throw InputError("not an EuRoC/ASL dataset: no mav0/cam0 folder", {dataset.string(), 0, ""});
  readCameras(options);
  readImu(options.calibration.empty());
  if (!options.calibration.empty()) {
    // A calibration of the user's replaces the folder's own (e.g. VINS-Fusion's EuRoC pinhole).
    CalibrationFolder calib = readCalibrationFolder(options.resolve(options.calibration, "calibration"),
                                                    static_cast<int>(cameras_.size()));
    for (std::size_t c = 0; c < cameras_.size(); ++c) {
      const auto& m = *calib.cameras[c].model;
      if (m.width() != cameras_[c].model->width() || m.height() != cameras_[c].model->height())
        throw InputError(fmt::format("cam{} calibration is {}x{}, the images are {}x{}", c, m.width(), m.height(),
                                     cameras_[c].model->width(), cameras_[c].model->height()),
                         {options.calibration, 0, "reader.calibration"});
      cameras_[c] = std::move(calib.cameras[c]);
    }
    imu_calibration_ = calib.imu;
  }
  loadMasks(cameras_, options);
  for (auto& f : frames_) f.t_ns += options.time_offset_ns;  // image time + offset = IMU time
  selectWindow(options);
}

void EurocReader::readCameras(const EurocReaderOptions& options) {
  std::vector<EurocImageList> lists;
  for (int c = 0; options.max_cameras == 0 || c < options.max_cameras; ++c) {
    const fs::path dir = mav0_ / fmt::format("cam{}", c);
    if (!fs::is_directory(dir)) {
      if (c < options.max_cameras)
        throw InputError(fmt::format("camera folder cam{} not found ({} cameras requested)", c, options.max_cameras),
                         {mav0_.string(), 0, ""});
      break;
    }
    camera::CameraCalibration calib = camera::loadCameraYaml(dir / "sensor.yaml");
    calib.name = fmt::format("cam{}", c);
    cameras_.push_back(std::move(calib));
    lists.push_back(readEurocImageList(dir));
  }
  // Pair every cam0 stamp with the nearest stamp of each other camera.
  const EurocImageList& base = lists.front();
  for (std::size_t i = 0; i < base.stamps.size(); ++i) {
    FrameFiles frame{base.stamps[i], {base.files[i]}};
    bool complete = true;
    for (std::size_t c = 1; c < lists.size() && complete; ++c) {
      const auto& s = lists[c].stamps;
      auto it = std::lower_bound(s.begin(), s.end(), frame.t_ns);
      std::size_t best = s.size();
      if (it != s.end()) best = static_cast<std::size_t>(it - s.begin());
      if (it != s.begin()) {
        const auto prev = static_cast<std::size_t>(it - s.begin()) - 1;
        if (best == s.size() || frame.t_ns - s[prev] < s[best] - frame.t_ns) best = prev;
      }
      if (best == s.size() || std::llabs(s[best] - frame.t_ns) > options.sync_tolerance_ns) {
        complete = false;
      } else {
        frame.paths.push_back(lists[c].files[best]);
      }
    }
    // A frame without a partner keeps the cameras found before the missing one (cam0 at least):
    // the run decides what to do with it (faults.stereo_partner), counted in unsynced_frames.
    if (!complete) ++unsynced_;
    frames_.push_back(std::move(frame));
  }
  if (unsynced_ == frames_.size() && lists.size() > 1)
    throw InputError("no image stamps of cam0 have partners in all cameras within the sync tolerance",
                     {mav0_.string(), 0, ""});
}

void EurocReader::readImu(bool calibration_required) {
  const fs::path dir = mav0_ / "imu0";
  const fs::path yaml = dir / "sensor.yaml";
  // The IMU's noise and rate come from the data: never from silent defaults.
  if (fs::exists(yaml)) {
    imu_calibration_ = readImuSensorYaml(yaml);
  } else if (calibration_required) {
    throw InputError("IMU calibration not found (noise densities, random walks, rate, T_BS); add it, or name a "
                     "calibration folder with --set reader.calibration=DIR",
                     {yaml.string(), 0, ""});
  }
  // In the file's order: duplicated, reordered or jumping stamps are faults in the data, which
  // the run counts and handles by its policies (faults.*), not errors in the file.
  imu_ = readEurocImuCsv(dir / "data.csv", true);
}

void EurocReader::selectWindow(const EurocReaderOptions& options) {
  const Timestamp t0 = frames_.front().t_ns;
  const Timestamp begin = t0 + fromSeconds(options.start_s);
  const Timestamp end = options.end_s > 0.0 ? t0 + fromSeconds(options.end_s) : frames_.back().t_ns;
  std::vector<FrameFiles> kept;
  std::size_t index = 0;
  for (auto& f : frames_) {
    if (f.t_ns < begin || f.t_ns > end) continue;
    if (index++ % static_cast<std::size_t>(options.stride) == 0) kept.push_back(std::move(f));
  }
  if (kept.empty())
    throw InputError(fmt::format("no image frames between start_s {} and end_s {}", options.start_s, options.end_s),
                     {mav0_.string(), 0, "start_s"});
  frames_ = std::move(kept);
  // The samples from the last one before the first frame to the first one at or after the last
  // frame, in file order (scanned: the stamps need not increase).
  std::size_t first = 0;
  while (first < imu_.size() && imu_[first].t_ns < frames_.front().t_ns) ++first;
  if (first > 0) --first;
  std::size_t last = first;
  while (last < imu_.size() && imu_[last].t_ns < frames_.back().t_ns) ++last;
  imu_begin_ = first;
  imu_end_ = std::min(imu_.size(), last + 1);
  rewind();
}

Timestamp EurocReader::firstFrameStamp() const { return frames_.front().t_ns; }
Timestamp EurocReader::lastFrameStamp() const { return frames_.back().t_ns; }

std::optional<Trajectory> EurocReader::groundTruth() const {
  for (const char* folder : {"state_groundtruth_estimate0", "mocap0"}) {
    const fs::path csv = mav0_ / folder / "data.csv";
    if (fs::exists(csv)) return readTrajectory(csv, TrajectoryFormat::Asl);
  }
  return std::nullopt;
}

void EurocReader::rewind() {
  next_imu_ = imu_begin_;
  next_frame_ = 0;
}

std::optional<Measurement> EurocReader::next() {
  const bool imu_left = next_imu_ < imu_end_;
  const bool frame_left = next_frame_ < frames_.size();
  if (!imu_left && !frame_left) return std::nullopt;
  if (imu_left && (!frame_left || imu_[next_imu_].t_ns <= frames_[next_frame_].t_ns)) return imu_[next_imu_++];
  const FrameFiles& f = frames_[next_frame_];
  ImageFrame frame;
  frame.t_ns = f.t_ns;
  frame.seq = next_frame_++;
  for (const auto& p : f.paths) frame.images.emplace_back(p, &readGrayImage);
  return frame;
}

namespace {

class EurocSource final : public SensorSource {
 public:
  EurocSource(const fs::path& dataset, const SourceOptions& options)
      : reader_(dataset, options), rig_(Rig::fromBodyFrame(reader_.cameras(), reader_.imu())) {}
  std::string name() const override { return "euroc"; }
  const Rig& rig() const override { return rig_; }
  std::optional<Measurement> next() override { return reader_.next(); }
  std::size_t frameCount() const override { return reader_.frameCount(); }
  std::map<std::string, double> counters() const override {
    return {{"unsynced_frames", static_cast<double>(reader_.unsyncedFrames())}};
  }
  std::optional<Trajectory> groundTruth() const override { return reader_.groundTruth(); }

 private:
  EurocReader reader_;
  Rig rig_;
};

}  // namespace

std::unique_ptr<SensorSource> makeEurocSource(const fs::path& dataset, const SourceOptions& options) {
  return std::make_unique<EurocSource>(dataset, options);
}

bool looksLikeEuroc(const fs::path& path) {
  return fs::is_directory(path / "mav0" / "cam0") || fs::is_directory(path / "cam0");
}

}  // namespace dlvins::io
