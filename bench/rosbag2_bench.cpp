// rosbag2 reading speed and memory (not a unit test: figures for the README).
//   rosbag2_bench speed [CLIP] [WORKDIR]   400-frame stereo bags of the real EuRoC clip (mono8 CDR
//                                          images + IMU), sqlite3 and MCAP none/lz4/zstd: frames/s
//   rosbag2_bench rss GB STORAGE COMPRESSION [WORKDIR]   a generated bag of GB gigabytes (the clip's
//                                          frames over and over), read through: peak RSS
//   rosbag2_bench read BAG                 reads BAG through in this (fresh) process: peak RSS
// Bags are written under WORKDIR (default /var/tmp/dlvins_rosbag2_bench) and deleted afterwards.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <cmath>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>

#include <fmt/format.h>

#include "dlvins/io/bag/bag_reader.h"
#include "dlvins/io/bag/ros_messages.h"
#include "dlvins/io/image_io.h"

namespace fs = std::filesystem;
using namespace dlvins;
using namespace dlvins::io::bag;

namespace {

struct Clip {
  std::vector<std::pair<Timestamp, std::vector<std::uint8_t>>> cam[2];
  std::vector<std::pair<Timestamp, std::vector<std::uint8_t>>> imu;
};

Clip loadClip(const fs::path& mav0, std::size_t frames) {
  Clip c;
  for (int cam = 0; cam < 2; ++cam) {
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(mav0 / fmt::format("cam{}", cam) / "data")) files.push_back(e.path());
    std::sort(files.begin(), files.end());
    files.resize(std::min(files.size(), frames));
    for (const auto& f : files) {
      const Timestamp t = std::stoll(f.stem().string());
      c.cam[cam].emplace_back(t, encodeImage(grayToImage(io::readGrayImage(f), t, fmt::format("cam{}", cam)),
                                             Serialization::cdr));
    }
  }
  std::ifstream in(mav0 / "imu0" / "data.csv");
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::stringstream ss(line);
    std::string field;
    std::vector<double> v;
    std::getline(ss, field, ',');
    const Timestamp t = std::stoll(field);
    while (std::getline(ss, field, ',')) v.push_back(std::stod(field));
    if (t > c.cam[0].back().first) break;
    ImuMsg m;
    m.header.stamp_ns = t;
    m.header.frame_id = "imu0";
    m.angular_velocity = {v[0], v[1], v[2]};
    m.linear_acceleration = {v[3], v[4], v[5]};
    c.imu.emplace_back(t, encodeImu(m, Serialization::cdr));
  }
  return c;
}

/// Writes the clip `repeat` times over (each pass shifted in time), messages in time order.
void writeClip(const fs::path& dir, const BagWriterOptions& o, const Clip& c, std::size_t repeat) {
  auto w = createBag(dir, o);
  const auto cam0 = w->addTopic("/cam0/image_raw", ros2TypeName(MessageKind::image));
  const auto cam1 = w->addTopic("/cam1/image_raw", ros2TypeName(MessageKind::image));
  const auto imu = w->addTopic("/imu0", ros2TypeName(MessageKind::imu));
  const Timestamp span = c.cam[0].back().first - c.cam[0].front().first + 50'000'000;
  for (std::size_t r = 0; r < repeat; ++r) {
    std::size_t k = 0;
    const Timestamp shift = static_cast<Timestamp>(r) * span;
    for (std::size_t i = 0; i < c.cam[0].size(); ++i) {
      while (k < c.imu.size() && c.imu[k].first <= c.cam[0][i].first) {
        w->write(imu, c.imu[k].first + shift, c.imu[k].second);
        ++k;
      }
      w->write(cam0, c.cam[0][i].first + shift, c.cam[0][i].second);
      if (i < c.cam[1].size()) w->write(cam1, c.cam[1][i].first + shift, c.cam[1][i].second);
    }
  }
  w->close();
}

std::uint64_t fieldKb(const char* key) {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(key, 0) == 0) return std::stoull(line.substr(std::strlen(key)));
  return 0;
}

std::uint64_t folderBytes(const fs::path& dir) {
  std::uint64_t n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.file_size();
  return n;
}

double seconds(std::chrono::steady_clock::time_point a) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
}

}  // namespace

int readThrough(const fs::path& dir);

int main(int argc, char** argv) {
  const std::string mode = argc > 1 ? argv[1] : "speed";
  const fs::path source = DLVINS_SOURCE_DIR;
  if (mode == "speed") {
    const fs::path clip = argc > 2 ? fs::path(argv[2]) : source / "../shared/data/euroc_MH_01_easy_clip/mav0";
    const fs::path work = argc > 3 ? fs::path(argv[3]) : fs::path("/var/tmp/dlvins_rosbag2_bench");
    const Clip c = loadClip(clip, 400);
    fmt::print("clip: {} stereo frames, {} IMU samples, {:.0f} KB per image\n", c.cam[0].size(), c.imu.size(),
               c.cam[0][0].second.size() / 1024.0);
    struct Case {
      const char* storage;
      const char* compression;
    };
    for (const Case k : {Case{"rosbag2/sqlite3", "none"}, Case{"rosbag2/mcap", "none"}, Case{"rosbag2/mcap", "lz4"},
                         Case{"rosbag2/mcap", "zstd"}}) {
      const fs::path dir = work / fmt::format("{}_{}", std::string(k.storage).substr(8), k.compression);
      fs::remove_all(dir);
      BagWriterOptions o;
      o.storage = k.storage;
      o.compression = k.compression;
      auto t0 = std::chrono::steady_clock::now();
      writeClip(dir, o, c, 1);
      const double write_s = seconds(t0);
      double best_raw = 1e9, best_decoded = 1e9;
      std::size_t images = 0;
      for (int pass = 0; pass < 3; ++pass) {
        // Container only: every message's bytes.
        t0 = std::chrono::steady_clock::now();
        auto r = openBag(dir);
        std::size_t n = 0;
        while (auto m = r->next()) n += m->data.size() > 0;
        best_raw = std::min(best_raw, seconds(t0));
        // As the bag source reads: images decoded to grey, IMU decoded.
        t0 = std::chrono::steady_clock::now();
        r = openBag(dir);
        images = 0;
        std::size_t checksum = 0;
        while (auto m = r->next()) {
          if (m->topic == 2) {
            checksum += static_cast<std::size_t>(decodeImu(m->data, Serialization::cdr).linear_acceleration.x());
          } else {
            checksum += imageToGray(decodeImage(m->data, Serialization::cdr)).pixels[1000];
            ++images;
          }
        }
        best_decoded = std::min(best_decoded, seconds(t0));
        if (checksum == 42) std::puts("");
      }
      const double frames = images / 2.0;
      fmt::print("{:16} {:5}  {:6.1f} MB  write {:5.2f} s  read {:7.0f} frames/s (container only {:7.0f} frames/s, "
                 "{:5.0f} MB/s)\n",
                 k.storage, k.compression, folderBytes(dir) / 1e6, write_s, frames / best_decoded, frames / best_raw,
                 folderBytes(dir) / 1e6 / best_raw);
      fs::remove_all(dir);
    }
    return 0;
  }
  if (mode == "rss" && argc >= 5) {
    const double gb = std::stod(argv[2]);
    const fs::path work = argc > 5 ? fs::path(argv[5]) : fs::path("/var/tmp/dlvins_rosbag2_bench");
    const fs::path dir = work / "rss_bag";
    fs::remove_all(dir);
    BagWriterOptions o;
    o.storage = argv[3];
    o.compression = argv[4];
    o.split_bytes = 1ull << 30;  // 1 GiB files, as a recorder would split
    auto t0 = std::chrono::steady_clock::now();
    {
      const Clip c = loadClip(source / "../shared/data/euroc_MH_01_easy_clip/mav0", 400);
      const double pass_bytes = 2.0 * c.cam[0].size() * c.cam[0][0].second.size();
      writeClip(dir, o, c, static_cast<std::size_t>(std::ceil(gb * 1e9 / pass_bytes)));
    }
    fmt::print("wrote {} ({} {}): {:.2f} GB in {} files, {:.0f} s\n", dir.string(), o.storage, o.compression,
               folderBytes(dir) / 1e9, std::distance(fs::directory_iterator(dir), fs::directory_iterator{}) - 1,
               seconds(t0));
    if (argc > 6 && std::string(argv[6]) == "keep") return 0;  // for `rosbag2_bench read DIR` in a fresh process
    const int rc = readThrough(dir);
    fs::remove_all(dir);
    return rc;
  }
  if (mode == "read" && argc == 3) return readThrough(argv[2]);
  std::cerr << "usage: rosbag2_bench speed [MAV0] [WORKDIR] | rss GB STORAGE COMPRESSION [WORKDIR [keep]] | read BAG\n";
  return 2;
}

int readThrough(const fs::path& dir) {
  {
    std::ofstream("/proc/self/clear_refs") << "5";  // resets VmHWM: the peak below is the reading's
    const std::uint64_t before = fieldKb("VmRSS:");
    auto t0 = std::chrono::steady_clock::now();
    auto r = openBag(dir);
    std::uint64_t n = 0, bytes = 0, max_rss = 0;
    while (auto m = r->next()) {
      bytes += m->data.size();
      if (++n % 2000 == 0) max_rss = std::max(max_rss, fieldKb("VmRSS:"));
    }
    const double read_s = seconds(t0);
    const std::uint64_t peak = std::max(max_rss, fieldKb("VmHWM:"));
    fmt::print("read {} messages, {:.2f} GB in {:.1f} s ({:.0f} MB/s); RSS before opening {:.1f} MB, peak while reading "
               "{:.1f} MB (+{:.1f} MB)\n",
               n, bytes / 1e9, read_s, bytes / 1e6 / read_s, before / 1024.0, peak / 1024.0,
               (static_cast<double>(peak) - static_cast<double>(before)) / 1024.0);
    return 0;
  }
}
