// Image decoding on the real clip: OpenCV's imread (libpng + zlib) against readGrayImage (our PNG
// decoder on libdeflate, issue 22's "cheaper decoding"), per image, median and mean over every
// cam0 and cam1 image, three passes (the first warms the page cache). One thread.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "dlvins/io/euroc/euroc_reader.h"
#include "dlvins/io/image_io.h"

namespace fs = std::filesystem;

int main(int argc, char** argv) {
  const fs::path mav0 = argc > 1 ? fs::path(argv[1]) : fs::path(DLVINS_SOURCE_DIR) / "../shared/data/euroc_MH_01_easy_clip/mav0";
  if (!fs::is_directory(mav0 / "cam0")) {
    std::printf("decode_bench: %s not found, skipped\n", mav0.c_str());
    return 0;
  }
  std::vector<fs::path> files;
  for (const char* cam : {"cam0", "cam1"})
    for (const auto& f : dlvins::io::readEurocImageList(mav0 / cam).files) files.push_back(f);
  const auto measure = [&](const char* name, auto&& decode) {
    std::vector<double> ms;
    std::size_t checksum = 0;
    for (int pass = 0; pass < 3; ++pass)
      for (const auto& f : files) {
        const auto t0 = std::chrono::steady_clock::now();
        checksum += decode(f);
        const double t = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        if (pass > 0) ms.push_back(t);
      }
    std::sort(ms.begin(), ms.end());
    double mean = 0.0;
    for (const double t : ms) mean += t / static_cast<double>(ms.size());
    std::printf("%-34s median %.3f ms, mean %.3f ms, p95 %.3f ms per image (%zu images, checksum %zu)\n", name,
                ms[ms.size() / 2], mean, ms[ms.size() * 95 / 100], ms.size(), checksum);
  };
  measure("OpenCV imread (libpng, zlib)", [](const fs::path& f) {
    const cv::Mat m = cv::imread(f.string(), cv::IMREAD_UNCHANGED);
    return static_cast<std::size_t>(m.at<std::uint8_t>(m.rows / 2, m.cols / 2));
  });
  measure("readGrayImage (ours, libdeflate)", [](const fs::path& f) {
    const dlvins::Image8U m = dlvins::io::readGrayImage(f);
    return static_cast<std::size_t>(m.pixels[m.pixels.size() / 2 + static_cast<std::size_t>(m.width) / 2]);
  });
  return 0;
}
