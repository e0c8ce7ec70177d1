// ROS 1 bag reading: speed (stereo frames/s) and peak memory. Not a timed unit test.
//   rosbag1_bench speed MAV0 DIR      400-frame stereo bags (raw mono8 + IMU) of the clip, written by
//                                     the ROS library into DIR, uncompressed and lz4; read 3 times each
//   rosbag1_bench write-big MAV0 BAG GB [none|lz4]   a bag of about GB gigabytes (the clip's frames repeated)
//   rosbag1_bench read BAG [--cold]   reads every message (and decodes images to grey); prints the
//                                     peak RSS (VmHWM) before and after, and the rate; then a
//                                     selection of the last second alone (a seek by the index).
//                                     --cold: drops the bag's pages from the page cache first
//                                     (posix_fadvise on that file only), so it is read from disk
#include <fcntl.h>
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include <fmt/format.h>

#include "dlvins/io/bag/bag_reader.h"
#include "dlvins/io/bag/ros_messages.h"
#include "support/clip_bag.h"

namespace {
namespace fs = std::filesystem;
using namespace dlvins::io::bag;

long statusKb(const char* key) {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(key, 0) == 0) return std::stol(line.substr(std::string(key).size()));
  return -1;
}

double cpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

struct Pass {
  double seconds = 0, cpu_seconds = 0;
  std::uint64_t images = 0, imu = 0, bytes = 0, checksum = 0;
};

Pass readBag(const fs::path& path, bool decode) {
  const auto t0 = std::chrono::steady_clock::now();
  const double c0 = cpuSeconds();
  auto reader = openBag(path);
  Pass p;
  std::vector<MessageKind> kinds;
  for (const auto& t : reader->topics()) kinds.push_back(messageKind(t.type));
  while (auto m = reader->next()) {
    p.bytes += m->data.size();
    if (kinds[m->topic] == MessageKind::image) {
      ++p.images;
      if (decode) p.checksum += imageToGray(decodeImage(m->data, Serialization::ros1)).pixels[1000];
    } else if (kinds[m->topic] == MessageKind::imu) {
      ++p.imu;
      if (decode) p.checksum += std::uint64_t(decodeImu(m->data, Serialization::ros1).linear_acceleration.x() != 0);
    }
  }
  p.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  p.cpu_seconds = cpuSeconds() - c0;
  return p;
}

void report(const std::string& label, const Pass& p) {
  // Wall time and CPU time (user + system): on a shared machine the CPU time is the steadier figure.
  fmt::print(
      "{:20s} wall {:6.3f} s {:6.0f} stereo frames/s {:5.0f} MB/s | cpu {:6.3f} s {:6.0f} frames/s "
      "({} images, {} imu, {} MB)\n",
      label, p.seconds, double(p.images) / 2 / p.seconds, double(p.bytes) / 1e6 / p.seconds, p.cpu_seconds,
      double(p.images) / 2 / p.cpu_seconds, p.images, p.imu, p.bytes / 1000000);
}

}  // namespace

int main(int argc, char** argv) {
  const std::string mode = argc > 1 ? argv[1] : "";
  try {
    if (mode == "speed" && argc == 4) {
      for (const std::string compression : {"none", "lz4"}) {
        dlvins::testing::ClipBagOptions options;
        options.compression = compression;
        options.frames = 400;
        options.keep_bytes = false;
        const fs::path bag = fs::path(argv[3]) / fmt::format("clip400_{}.bag", compression);
        const auto written = dlvins::testing::writeClipBag(argv[2], bag, options);
        fmt::print("{}: {} messages, {:.1f} MB\n", bag.string(), written.messages.size(), double(written.bytes) / 1e6);
        for (int run = 0; run < 3; ++run) {
          report(fmt::format("{} read", compression), readBag(bag, false));
          report(fmt::format("{} read+decode", compression), readBag(bag, true));
        }
        fs::remove(bag);
      }
      return 0;
    }
    if (mode == "write-big" && argc >= 5) {
      dlvins::testing::ClipBagOptions options;
      options.compression = argc > 5 ? argv[5] : "none";
      options.keep_bytes = false;
      const double gb = std::stod(argv[4]);
      // 400 stereo raw frames of 752x480 are about 290 MB.
      options.repeat = std::size_t(gb * 1e9 / 290e6 + 0.999);
      options.repeat_period_ns = 25'000'000'000;  // the clip spans 20 s
      const auto t0 = std::chrono::steady_clock::now();
      const auto written = dlvins::testing::writeClipBag(argv[2], argv[3], options);
      fmt::print("wrote {} ({} messages, {:.2f} GB) in {:.1f} s\n", argv[3], written.messages.size(),
                 double(written.bytes) / 1e9,
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      return 0;
    }
    if (mode == "read" && (argc == 3 || (argc == 4 && std::string(argv[3]) == "--cold"))) {
      if (argc == 4) {
        const int fd = ::open(argv[2], O_RDONLY);
        if (fd < 0 || ::fdatasync(fd) != 0 || ::posix_fadvise(fd, 0, 0, POSIX_FADV_DONTNEED) != 0)
          throw std::runtime_error("cannot drop the bag's cached pages");
        ::close(fd);
      }
      fmt::print("VmHWM before opening: {} kB\n", statusKb("VmHWM:"));
      const Pass p = readBag(argv[2], true);
      report("read+decode", p);
      fmt::print("VmHWM after reading {:.2f} GB: {} kB (VmRSS now {} kB)\n", double(fs::file_size(argv[2])) / 1e9,
                 statusKb("VmHWM:"), statusKb("VmRSS:"));
      const auto t0 = std::chrono::steady_clock::now();
      auto reader = openBag(argv[2]);
      dlvins::Timestamp last = 0;
      for (const auto& t : reader->topics()) last = std::max(last, t.last_ns);
      reader->select({}, last - 1'000'000'000, 0);
      std::size_t n = 0;
      while (reader->next()) ++n;
      fmt::print("open + select(last second) + read its {} messages: {:.3f} s\n", n,
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      return 0;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rosbag1_bench: %s\n", e.what());
    return 1;
  }
  std::fprintf(stderr, "usage: rosbag1_bench speed MAV0 DIR | write-big MAV0 BAG GB [none|lz4] | read BAG\n");
  return 2;
}
