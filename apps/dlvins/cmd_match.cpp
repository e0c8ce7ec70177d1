// dlvins match / dlvins bench match: match the features of two images (files in `dlvins extract`'s
// format), or time a matcher.
#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <memory>
#include <random>
#include <sstream>

#include <fmt/format.h>

#include "common.h"
#include "dlvins/core/atomic_write.h"
#include "dlvins/core/error.h"
#include "dlvins/core/so3.h"
#include "dlvins/core/virtual_focal.h"
#include "dlvins/dnn/learned_extractors.h"
#include "dlvins/dnn/lightglue_matcher.h"
#include "dlvins/frontend/extractor.h"
#include "dlvins/frontend/matcher.h"
#include "dlvins/io/euroc/euroc_reader.h"
#include "dlvins/io/image_io.h"
#include "dlvins/io/text_table.h"

namespace dlvins::app {
namespace {

namespace fs = std::filesystem;

struct MatchArgs {
  std::string matcher = "lightglue";
  std::string extractor;  ///< whose features these are (picks the default checkpoint)
  std::string features0, features1, image_size, out, json, images, stereo;
  bool no_adaptive = false;
  int keypoints = 256, batch = 1, runs = 50;
  frontend::MatcherOptions options;
};

/// "WxH" -> (W, H); InputError naming --image-size otherwise.
std::pair<int, int> parseSize(const std::string& text) {
  int w = 0, h = 0;
  char x = 0, rest = 0;
  std::istringstream in(text);
  if (!(in >> w >> x >> h) || (x != 'x' && x != 'X') || in >> rest || w <= 0 || h <= 0)
    throw InputError(fmt::format("'{}' is not WIDTHxHEIGHT (e.g. 752x480)", text), {"", 0, "--image-size"});
  return {w, h};
}

/// Reads a file written by `dlvins extract`: header x,y,score[,scale,orientation],d0..dD-1.
frontend::MatchFeatures readFeatures(const std::string& path, int width, int height) {
  const io::TextTable table = io::readTextTable(path, io::Delimiter::Comma);
  if (table.rows.empty()) throw InputError("empty file (expected a header x,y,score,d0,...)", {path, 1, "header"});
  const io::TextRow& head = table.rows.front();
  const std::vector<std::string>& header = head.fields;
  int cx = -1, cy = -1, cscale = -1, cori = -1;
  std::vector<int> cd;
  for (int c = 0; c < static_cast<int>(header.size()); ++c) {
    const std::string& h = header[static_cast<std::size_t>(c)];
    if (h == "x") cx = c;
    else if (h == "y") cy = c;
    else if (h == "scale") cscale = c;
    else if (h == "orientation") cori = c;
    else if (h.size() > 1 && h[0] == 'd' &&
             std::all_of(h.begin() + 1, h.end(), [](unsigned char ch) { return std::isdigit(ch) != 0; }))
      cd.push_back(c);
  }
  if (cx < 0 || cy < 0) throw InputError("the header has no x and y columns", table.at(head, "header"));
  frontend::MatchFeatures f;
  f.width = width;
  f.height = height;
  f.descriptors.resize(static_cast<Eigen::Index>(table.rows.size() - 1), static_cast<Eigen::Index>(cd.size()));
  for (std::size_t r = 1; r < table.rows.size(); ++r) {
    const io::TextRow& row = table.rows[r];
    if (row.fields.size() != header.size())
      throw InputError(fmt::format("{} values, the header has {}", row.fields.size(), header.size()),
                       table.at(row, "row"));
    const auto number = [&](int c) {
      return table.number(row, static_cast<std::size_t>(c), header[static_cast<std::size_t>(c)]);
    };
    const Eigen::Vector2d px(number(cx), number(cy));
    if (px.x() < -0.5 || px.y() < -0.5 || px.x() > width - 0.5 || px.y() > height - 0.5)
      throw InputError(fmt::format("keypoint ({:.1f}, {:.1f}) lies outside the {}x{} image (check --image-size)", px.x(),
                                   px.y(), width, height),
                       table.at(row, "x,y"));
    f.px.push_back(px);
    if (cscale >= 0) f.scales.push_back(static_cast<float>(number(cscale)));
    if (cori >= 0) f.orientations.push_back(static_cast<float>(number(cori)));
    for (std::size_t j = 0; j < cd.size(); ++j)
      f.descriptors(static_cast<Eigen::Index>(r - 1), static_cast<Eigen::Index>(j)) = static_cast<float>(number(cd[j]));
  }
  if (cd.empty() && !f.px.empty())
    throw InputError("no descriptor columns (d0, d1, ...): extract without --no-descriptors", table.at(head, "header"));
  return f;
}

std::unique_ptr<frontend::Matcher> makeFromArgs(MatchArgs& a) {
  dnn::registerLearnedExtractors();
  a.options.name = a.matcher;
  if (a.no_adaptive) a.options.depth_confidence = a.options.width_confidence = -1.0;
  return frontend::makeMatcher(a.options, a.extractor);
}

void addCommon(CLI::App* cmd, MatchArgs& a) {
  cmd->add_option("--matcher", a.matcher, "lightglue or nn")->capture_default_str();
  cmd->add_option("--checkpoint", a.options.checkpoint,
                  "LightGlue weights: a file or a model name (`dlvins models`); default: the one for --extractor");
  cmd->add_option("--extractor", a.extractor,
                  "the extractor the features come from (superpoint, aliked, xfeat, sift, raco, disk): picks the "
                  "default checkpoint");
  cmd->add_option("--models-dir", a.options.models_dir, "checkpoints are looked for here first");
  cmd->add_flag("--no-adaptive", a.no_adaptive, "LightGlue without early exit and point pruning");
  cmd->add_option("--filter-threshold", a.options.filter_threshold, "LightGlue: minimum match score")
      ->capture_default_str();
  cmd->add_option("--ratio", a.options.ratio, "nn: Lowe's ratio")->capture_default_str();
  cmd->add_option("--threads", a.options.threads, "LibTorch intra-op threads, 0 = default")->capture_default_str();
  cmd->add_option("--device", a.options.device, "cpu or cuda")->capture_default_str();
}

void runMatch(MatchArgs a) {
  const auto [w, h] = parseSize(a.image_size);
  const frontend::MatchFeatures f0 = readFeatures(a.features0, w, h), f1 = readFeatures(a.features1, w, h);
  auto matcher = makeFromArgs(a);
  const std::vector<frontend::Match> matches = matcher->match(f0, f1);
  fmt::memory_buffer csv;
  fmt::format_to(std::back_inserter(csv), "i,j,score\n");
  for (const auto& m : matches) fmt::format_to(std::back_inserter(csv), "{},{},{:.6g}\n", m.i, m.j, m.score);
  if (a.out.empty()) {
    fmt::print("{}", std::string_view(csv.data(), csv.size()));
  } else {
    writeFileAtomically(a.out, std::string_view(csv.data(), csv.size()));
    fmt::print("{} matches between {} ({} keypoints) and {} ({} keypoints) written to {}\n", matches.size(),
               a.features0, f0.size(), a.features1, f1.size(), a.out);
  }
}

/// Random features: keypoints uniform in a 752x480 image, unit descriptors of `dim`.
frontend::MatchFeatures randomFeatures(int n, int dim, bool sift, std::mt19937& rng) {
  frontend::MatchFeatures f;
  f.width = 752;
  f.height = 480;
  std::uniform_real_distribution<double> ux(0.0, 751.0), uy(0.0, 479.0), ua(-3.14159, 3.14159), us(1.0, 12.0);
  std::normal_distribution<float> g;
  f.descriptors.resize(n, dim);
  for (int i = 0; i < n; ++i) {
    f.px.emplace_back(ux(rng), uy(rng));
    for (int j = 0; j < dim; ++j) f.descriptors(i, j) = g(rng);
    if (sift) {
      f.scales.push_back(static_cast<float>(us(rng)));
      f.orientations.push_back(static_cast<float>(ua(rng)));
    }
  }
  f.descriptors.rowwise().normalize();
  return f;
}

double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5))];
}


/// Matches on the stereo pairs of an EuRoC folder, checked against its calibration: the share of
/// matches within 1 px (and 3 px) of their epipolar line, in pixels of the virtual focal.
void runStereoQuality(MatchArgs& a, frontend::Matcher& matcher) {
  io::EurocReader reader(a.stereo);
  const auto& cams = reader.cameras();
  if (cams.size() < 2) throw InputError("needs cam0 and cam1", {a.stereo, 0, "--stereo"});
  const SE3 T_C1_C0 = cams[1].T_B_C.inverse() * cams[0].T_B_C;
  const Eigen::Matrix3d E = so3::hat(T_C1_C0.translation()) * T_C1_C0.rotation();
  frontend::ExtractorOptions eo;
  eo.models_dir = a.options.models_dir;
  const auto extractor = frontend::makeExtractor(a.extractor, eo);
  int pairs = 0;
  std::size_t matches = 0, within1 = 0, within3 = 0;
  std::vector<double> ms;
  const int stride = 10;  // every 10th frame: 40 pairs of the 400-frame clip
  int index = 0;
  while (auto m = reader.next()) {
    const auto* f = std::get_if<ImageFrame>(&*m);
    if (!f || f->images.size() < 2 || index++ % stride != 0) continue;
    const Image8U& l = f->images[0].get();
    const Image8U& r = f->images[1].get();
    const auto k = extractor->extractBatch({&l, &r}, a.keypoints, {});
    const auto f0 = frontend::toMatchFeatures(k[0], l.width, l.height), f1 = frontend::toMatchFeatures(k[1], r.width, r.height);
    const auto t0 = std::chrono::steady_clock::now();
    const auto found = matcher.match(f0, f1);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    ++pairs;
    for (const auto& x : found) {
      Eigen::Vector3d b0, b1;
      if (!cams[0].model->unproject(f0.px[static_cast<std::size_t>(x.i)], b0) ||
          !cams[1].model->unproject(f1.px[static_cast<std::size_t>(x.j)], b1) || b1.z() <= 1e-6)
        continue;
      const Eigen::Vector3d line = E * b0;
      const double d = kVirtualFocalPx * std::abs((b1 / b1.z()).dot(line)) / line.head<2>().norm();
      ++matches;
      within1 += d <= 1.0;
      within3 += d <= 3.0;
    }
    if (pairs == a.runs) break;
  }
  if (pairs == 0) throw InputError("no stereo frames", {a.stereo, 0, "--stereo"});
  const double share1 = matches ? static_cast<double>(within1) / static_cast<double>(matches) : 0.0;
  const double share3 = matches ? static_cast<double>(within3) / static_cast<double>(matches) : 0.0;
  fmt::print("{} on {} stereo pairs of {} ({} features, {} keypoints): {:.1f} matches per pair, {:.1f} % within 1 px "
             "of the epipolar line, {:.1f} % within 3 px; median {:.2f} ms per pair\n",
             matcher.name(), pairs, a.stereo, a.extractor, a.keypoints,
             static_cast<double>(matches) / pairs, 100.0 * share1, 100.0 * share3, percentile(ms, 0.5));
  if (!a.json.empty()) {
    nlohmann::json j;
    j["matcher"] = matcher.name();
    j["extractor"] = a.extractor;
    j["keypoints"] = a.keypoints;
    j["pairs"] = pairs;
    j["matches_per_pair"] = static_cast<double>(matches) / pairs;
    j["epipolar_1px_share"] = share1;
    j["epipolar_3px_share"] = share3;
    j["median_ms"] = percentile(ms, 0.5);
    writeJson(j, a.json);
  }
}

void runBenchMatch(MatchArgs a) {
  if (a.extractor.empty()) a.extractor = "superpoint";
  if (a.batch < 1) throw InputError("must be at least 1", {"", 0, "--batch"});
  if (a.runs < 1) throw InputError("must be at least 1", {"", 0, "--runs"});
  if (a.keypoints < 2) throw InputError("must be at least 2", {"", 0, "--keypoints"});
  auto matcher = makeFromArgs(a);
  if (!a.stereo.empty()) {
    runStereoQuality(a, *matcher);
    return;
  }
  // Inputs: consecutive frames of a folder (features from --extractor), or random features.
  std::vector<frontend::MatchFeatures> frames;
  if (!a.images.empty()) {
    std::vector<fs::path> files;
    std::error_code ec;
    if (!fs::is_directory(a.images, ec)) throw InputError("not a directory", {a.images, 0, "--images"});
    for (const auto& e : fs::directory_iterator(a.images))
      if (e.path().extension() == ".png") files.push_back(e.path());
    std::sort(files.begin(), files.end());
    if (files.size() < 2) throw InputError("fewer than 2 .png images", {a.images, 0, "--images"});
    if (files.size() > static_cast<std::size_t>(a.runs) + 1) files.resize(static_cast<std::size_t>(a.runs) + 1);
    frontend::ExtractorOptions eo;
    eo.models_dir = a.options.models_dir;
    const auto extractor = frontend::makeExtractor(a.extractor, eo);
    for (const auto& f : files) {
      const Image8U im = io::readGrayImage(f);
      frames.push_back(frontend::toMatchFeatures(extractor->extract(im, a.keypoints, nullptr), im.width, im.height));
    }
  } else {
    std::mt19937 rng(7);
    const int dim = dnn::extractorDescriptorSize(a.extractor);
    if (dim == 0)
      throw InputError(fmt::format("no known descriptor size for extractor '{}' (superpoint, aliked, xfeat, sift, "
                                   "raco, disk)", a.extractor),
                       {"", 0, "--extractor"});
    for (int i = 0; i <= a.runs; ++i)
      frames.push_back(randomFeatures(a.keypoints, dim, a.extractor == "sift", rng));
  }
  const int pairs = static_cast<int>(frames.size()) - 1;
  std::vector<double> ms;
  double layers = 0.0, matches = 0.0;
  for (int warm = 0; warm < 2; ++warm) (void)matcher->match(frames[0], frames[1]);
  for (int p = 0; p < pairs; ++p) {
    std::vector<std::pair<const frontend::MatchFeatures*, const frontend::MatchFeatures*>> batch;
    for (int b = 0; b < a.batch; ++b) {
      const int q = (p + b) % pairs;  // a batch of 2: this pair and the next
      batch.emplace_back(&frames[static_cast<std::size_t>(q)], &frames[static_cast<std::size_t>(q) + 1]);
    }
    const auto t0 = std::chrono::steady_clock::now();
    const auto result = matcher->matchBatch(batch);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    layers += matcher->lastStats().layers;
    matches += static_cast<double>(result[0].size());
  }
  const double median = percentile(ms, 0.5), p90 = percentile(ms, 0.9);
  fmt::print("{} ({} features, {} keypoints, batch {}, {}) on {} {}: median {:.2f} ms, p90 {:.2f} ms per call, "
             "{:.2f} layers, {:.1f} matches per pair\n",
             matcher->name(), a.extractor, a.keypoints, a.batch, a.no_adaptive ? "adaptive off" : "adaptive on", pairs,
             a.images.empty() ? "random pairs" : "consecutive frames", median, p90, layers / pairs, matches / pairs);
  if (!a.json.empty()) {
    nlohmann::json j;
    j["matcher"] = matcher->name();
    j["extractor"] = a.extractor;
    j["keypoints"] = a.keypoints;
    j["batch"] = a.batch;
    j["adaptive"] = !a.no_adaptive;
    j["median_ms"] = median;
    j["p90_ms"] = p90;
    j["mean_layers"] = layers / pairs;
    j["mean_matches"] = matches / pairs;
    j["calls"] = pairs;
    writeJson(j, a.json);
  }
}

}  // namespace

void registerMatch(CLI::App& app) {
  auto a = std::make_shared<MatchArgs>();
  CLI::App* cmd = app.add_subcommand(
      "match",
      "Match the features of two images (files written by `dlvins extract`) and write one CSV row per match: "
      "i,j,score (row indices into the two files, best first within i order).");
  addCommon(cmd, *a);
  cmd->add_option("--features0", a->features0, "features of the first image (dlvins extract's CSV)")->required();
  cmd->add_option("--features1", a->features1, "features of the second image")->required();
  cmd->add_option("--image-size", a->image_size, "WIDTHxHEIGHT of both images, e.g. 752x480")->required();
  cmd->add_option("--out", a->out, "CSV file (default: standard output)");
  cmd->callback([a] { runMatch(*a); });
}

void registerBenchMatch(CLI::App& bench) {
  auto a = std::make_shared<MatchArgs>();
  CLI::App* cmd = bench.add_subcommand(
      "match",
      "Latency of a matcher per call (median, p90; two warm-up calls excluded): random features of --extractor's "
      "descriptor size, or features of consecutive images of --images.");
  addCommon(cmd, *a);
  cmd->add_option("--keypoints", a->keypoints, "keypoints per image")->capture_default_str();
  cmd->add_option("--batch", a->batch, "pairs per call (2: the temporal and the stereo pair)")->capture_default_str();
  cmd->add_option("--runs", a->runs, "timed calls")->capture_default_str();
  cmd->add_option("--images", a->images, "folder of .png images: match consecutive frames (e.g. mav0/cam0/data)");
  cmd->add_option("--stereo", a->stereo,
                  "an EuRoC/ASL folder: match cam0 to cam1 on every 10th frame (up to --runs) and report the share of "
                  "matches within 1 px of the epipolar line of the calibration");
  cmd->add_option("--json", a->json, "also write {\"median_ms\",\"p90_ms\",\"mean_layers\",...} here");
  cmd->callback([a] { runBenchMatch(*a); });
}

}  // namespace dlvins::app
