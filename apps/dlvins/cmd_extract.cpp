// dlvins extract / dlvins bench extract: run one extractor on an image or a folder of images.
#include <sys/resource.h>

#include <time.h>

#include <algorithm>
#include <chrono>
#include <memory>

#include <fmt/format.h>

#include "common.h"
#include "dlvins/core/atomic_write.h"
#include "dlvins/core/error.h"
#include "dlvins/dnn/learned_extractors.h"
#include "dlvins/frontend/extractor.h"
#include "dlvins/io/image_io.h"

namespace dlvins::app {
namespace {

namespace fs = std::filesystem;

struct ExtractArgs {
  std::string extractor;
  std::string image;
  std::string images;
  std::string out;
  std::string json;
  int max_keypoints = 1024;
  int frames = 100;
  bool official = false;
  bool no_descriptors = false;
  frontend::ExtractorOptions options;
};

std::unique_ptr<frontend::Extractor> makeFromArgs(ExtractArgs& a) {
  dnn::registerLearnedExtractors();
  a.options.preprocess = a.official ? "official" : "letterbox";
  a.options.descriptors = !a.no_descriptors;
  return frontend::makeExtractor(a.extractor, a.options);
}

void addCommon(CLI::App* cmd, ExtractArgs& a) {
  cmd->add_option("--extractor", a.extractor, "extractor name (gftt, xfeat, ...)")->required();
  cmd->add_option("--max-keypoints", a.max_keypoints, "keypoint cap")->capture_default_str();
  cmd->add_flag("--official-preprocessing", a.official,
                "each repository's own pre-processing (XFeat: resize to a multiple of 32) instead of the paper's "
                "letterbox padding");
  cmd->add_option("--models-dir", a.options.models_dir, "checkpoints are looked for here first");
  cmd->add_option("--model", a.options.model, "checkpoint variant, e.g. aliked-n16 (default: the extractor's)");
  cmd->add_option("--device", a.options.device, "cpu or cuda")->capture_default_str();
  cmd->add_option("--threads", a.options.threads, "LibTorch intra-op threads, 0 = default")->capture_default_str();
  cmd->add_flag("--no-descriptors", a.no_descriptors, "skip the descriptor head");
}

void runExtract(ExtractArgs a) {
  const Image8U image = io::readGrayImage(a.image);
  auto ex = makeFromArgs(a);
  const frontend::Keypoints k = ex->extract(image, a.max_keypoints, nullptr);
  fmt::memory_buffer csv;
  const bool oriented = k.scales.size() == k.size() && k.orientations.size() == k.size() && k.size() > 0;
  fmt::format_to(std::back_inserter(csv), "{}", oriented ? "x,y,score,scale,orientation" : "x,y,score");
  for (Eigen::Index j = 0; j < k.descriptors.cols(); ++j) fmt::format_to(std::back_inserter(csv), ",d{}", j);
  fmt::format_to(std::back_inserter(csv), "\n");
  for (size_t i = 0; i < k.size(); ++i) {
    fmt::format_to(std::back_inserter(csv), "{:.3f},{:.3f},{:.6g}", k.px[i].x(), k.px[i].y(), k.scores[i]);
    if (oriented) fmt::format_to(std::back_inserter(csv), ",{:.6g},{:.6g}", k.scales[i], k.orientations[i]);
    for (Eigen::Index j = 0; j < k.descriptors.cols(); ++j)
      fmt::format_to(std::back_inserter(csv), ",{:.6g}", k.descriptors(static_cast<Eigen::Index>(i), j));
    fmt::format_to(std::back_inserter(csv), "\n");
  }
  if (a.out.empty()) {
    fmt::print("{}", std::string_view(csv.data(), csv.size()));
  } else {
    writeFileAtomically(a.out, std::string_view(csv.data(), csv.size()));
    fmt::print("{} keypoints ({}-d descriptors) from {} ({}x{}) written to {}\n", k.size(), k.descriptors.cols(),
               a.image, image.width, image.height, a.out);
  }
}

double peakRssMb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;  // ru_maxrss is in KiB on Linux
}

/// CPU time of the whole process (user + system) [ms]: with busy cores it tells what the work costs.
double processCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

void runBench(ExtractArgs a) {
  std::vector<fs::path> files;
  std::error_code ec;
  if (!fs::is_directory(a.images, ec)) throw InputError("not a directory", {a.images, 0, "--images"});
  for (const auto& e : fs::directory_iterator(a.images)) {
    const auto ext = e.path().extension().string();
    if (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".pgm") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) throw InputError("no images (.png, .jpg, .pgm) in this directory", {a.images, 0, "--images"});
  if (a.frames > 0 && files.size() > static_cast<size_t>(a.frames)) files.resize(static_cast<size_t>(a.frames));
  auto ex = makeFromArgs(a);  // includes the warm-up pass
  std::vector<double> ms, cpu_ms;
  size_t keypoints = 0;
  for (const auto& f : files) {
    const Image8U im = io::readGrayImage(f);
    const double c0 = processCpuMs();
    const auto t0 = std::chrono::steady_clock::now();
    const auto k = ex->extract(im, a.max_keypoints, nullptr);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    cpu_ms.push_back(processCpuMs() - c0);
    keypoints += k.size();
  }
  const auto pct = [](std::vector<double> v, double q) {
    std::sort(v.begin(), v.end());
    const size_t i = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size() - 1) + 0.5));
    return v[i];
  };
  const double median = pct(ms, 0.5), p90 = pct(ms, 0.9), rss = peakRssMb(), cpu = pct(cpu_ms, 0.5);
  fmt::print(
      "{} on {} frames: median {:.2f} ms, p90 {:.2f} ms (median CPU time {:.2f} ms, all threads), peak RSS {:.0f} "
      "MB, {:.0f} keypoints/frame\n",
      a.extractor, ms.size(), median, p90, cpu, rss, static_cast<double>(keypoints) / static_cast<double>(ms.size()));
  if (!a.json.empty()) {
    nlohmann::json j;
    j["extractor"] = a.extractor;
    j["median_ms"] = median;
    j["p90_ms"] = p90;
    j["peak_rss_mb"] = rss;
    j["frames"] = ms.size();
    j["median_cpu_ms"] = cpu;
    writeJson(j, a.json);
  }
}

}  // namespace

void registerExtract(CLI::App& app) {
  auto a = std::make_shared<ExtractArgs>();
  CLI::App* cmd = app.add_subcommand(
      "extract",
      "Run an extractor on one grey image and write one CSV row per keypoint, best first: x,y,score,d0..dD-1 "
      "(SIFT adds scale,orientation after score). "
      "Coordinates are pixels of the original image with (0,0) = the centre of the top-left pixel (OpenCV's "
      "convention); descriptors are L2-normalised (none for gftt or with --no-descriptors).");
  addCommon(cmd, *a);
  cmd->add_option("--image", a->image, "image file (converted to grey)")->required();
  cmd->add_option("--out", a->out, "CSV file (default: standard output)");
  cmd->callback([a] { runExtract(*a); });
}

void registerBench(CLI::App& app) {
  auto a = std::make_shared<ExtractArgs>();
  CLI::App* bench = app.add_subcommand(
      "bench", "Sweeps over front-ends x datasets x modes with their tables (sweep, report), and benchmarks of single "
               "components (extract, match).");
  bench->require_subcommand(1);
  CLI::App* cmd = bench->add_subcommand(
      "extract",
      "Per-frame latency (median, p90; warm-up and image decoding excluded) and peak RSS of an extractor over the "
      "images of a folder (sorted by name).");
  addCommon(cmd, *a);
  cmd->add_option("--images", a->images, "folder of images, e.g. mav0/cam0/data")->required();
  cmd->add_option("--frames", a->frames, "at most this many images, 0 = all")->capture_default_str();
  cmd->add_option("--json", a->json, "also write {\"median_ms\",\"p90_ms\",\"peak_rss_mb\",\"frames\"} here");
  cmd->callback([a] { runBench(*a); });
  registerBenchMatch(*bench);
  registerBenchSweep(*bench);
}

}  // namespace dlvins::app
