// dlvins vocab train: a BRIEF bag-of-words vocabulary (--loop bow) or VLAD centres on DINOv2
// features (--vlad, for --loop anyloc) from folders of images.
#include <algorithm>
#include <cctype>
#include <chrono>
#include <memory>

#include <fmt/format.h>

#include "common.h"
#include "dlvins/core/error.h"
#include "dlvins/io/image_io.h"
#include "dlvins/loop/bow/brief_extractor.h"
#include "dlvins/loop/bow/vocabulary.h"
#include "dlvins/dnn/dinov2.h"
#include "dlvins/loop/vlad/vlad_training.h"

namespace dlvins::app {
namespace {

namespace fs = std::filesystem;

struct VocabTrainArgs {
  std::vector<std::string> images;
  int k = 10;
  int levels = 5;
  std::string out;
  int max_corners = 500;
  int every = 1;
  std::uint64_t seed = 1;
  // --vlad
  bool vlad = false;
  int clusters = 32;
  std::string dinov2;
  std::string models_dir;
  int input_width = 0;
  int layer = -1;
  std::string facet;
  int threads = 1;
  std::size_t max_features = 100000;
};

bool isImage(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".pgm" || ext == ".bmp" || ext == ".tif" ||
         ext == ".tiff";
}

/// The images of one folder (not recursive), sorted by name; InputError naming the folder when it
/// is missing, not a folder, or holds no image.
std::vector<fs::path> imagesIn(const std::string& dir) {
  std::error_code ec;
  if (!fs::exists(dir, ec)) throw InputError("image folder not found", {dir, 0, "--images"});
  if (!fs::is_directory(dir, ec)) throw InputError("not a folder (give folders of images)", {dir, 0, "--images"});
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.is_regular_file() && isImage(e.path())) files.push_back(e.path());
  if (ec) throw InputError("cannot list the folder: " + ec.message(), {dir, 0, "--images"});
  if (files.empty())
    throw InputError("no images (*.png, *.jpg, *.jpeg, *.pgm, *.bmp, *.tif) in the folder", {dir, 0, "--images"});
  std::sort(files.begin(), files.end());
  return files;
}

void runVladTrain(const VocabTrainArgs& a, const std::vector<fs::path>& files) {
  if (a.clusters < 1) throw InputError("must be at least 1", {"", 0, "--clusters"});
  dnn::Dinov2Options net_options;
  if (a.input_width > 0) net_options.input_width = a.input_width;
  net_options.threads = a.threads;
  if (a.layer >= 0) net_options.layer = a.layer;
  if (!a.facet.empty()) net_options.facet = a.facet;
  const auto net = dnn::Dinov2::load(dnn::Dinov2::resolveCheckpoint(a.dinov2, a.models_dir, "--dinov2"), net_options);
  loop::VladTrainOptions o;
  o.k = a.clusters;
  o.seed = a.seed;
  o.max_features = a.max_features;
  const auto t0 = std::chrono::steady_clock::now();
  const loop::VladVocabulary v = loop::trainVladVocabulary(*net, files, o);
  v.save(a.out);
  fmt::print("VLAD centres: k {} dim {} ({}-d descriptors) from {} images ({}), {:.1f} s; written to {}\n", v.k(), v.dim(),
             v.descriptorSize(), files.size(), v.features(),
             std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), a.out);
}

void runVocabTrain(const VocabTrainArgs& a) {
  if (a.every < 1) throw InputError("must be at least 1", {"", 0, "--every"});
  if (a.vlad) {
    if (a.input_width < 0) throw InputError("must be >= 0", {"", 0, "--input-width"});
    if (a.threads < 0) throw InputError("must be >= 0", {"", 0, "--threads"});
    std::vector<fs::path> files;
    for (const auto& dir : a.images) {
      const auto in_dir = imagesIn(dir);
      for (std::size_t i = 0; i < in_dir.size(); i += static_cast<std::size_t>(a.every))
        files.push_back(in_dir[i]);
    }
    runVladTrain(a, files);
    return;
  }
  if (a.max_corners < 1) throw InputError("must be at least 1", {"", 0, "--max-corners"});
  if (a.every < 1) throw InputError("must be at least 1", {"", 0, "--every"});
  try {
    loop::Vocabulary::checkShape(a.k, a.levels);
  } catch (const InputError& e) {
    throw InputError(e.detail(), {"", 0, "--" + e.where().field});
  }
  std::vector<fs::path> files;
  for (const auto& dir : a.images) {
    const auto in_dir = imagesIn(dir);
    for (std::size_t i = 0; i < in_dir.size(); i += static_cast<std::size_t>(a.every)) files.push_back(in_dir[i]);
  }
  const auto t0 = std::chrono::steady_clock::now();
  const loop::BriefExtractor brief;
  std::vector<std::vector<loop::BriefDescriptor>> descriptors(files.size());
  std::vector<Eigen::Vector2d> px;
  std::size_t total = 0;
  for (std::size_t i = 0; i < files.size(); ++i) {
    brief.detectAndCompute(io::readGrayImage(files[i]), a.max_corners, px, descriptors[i]);
    total += descriptors[i].size();
  }
  const auto t1 = std::chrono::steady_clock::now();
  fmt::print("{} images from {} folder(s): {} BRIEF descriptors on GFTT corners (at most {} per image), {:.1f} s\n",
             files.size(), a.images.size(), total, a.max_corners, std::chrono::duration<double>(t1 - t0).count());
  const loop::Vocabulary v = loop::Vocabulary::train(descriptors, a.k, a.levels, a.seed);
  const auto t2 = std::chrono::steady_clock::now();
  v.save(a.out);
  fmt::print(
      "vocabulary k {} levels {}: {} nodes, {} words, descriptor {}; trained in {:.1f} s; written to {} ({} "
      "bytes)\n",
      v.k(), v.levels(), v.nodes(), v.words(), v.descriptorType(), std::chrono::duration<double>(t2 - t1).count(),
      a.out, fs::file_size(a.out));
}

}  // namespace

void registerVocab(CLI::App& app) {
  CLI::App* vocab =
      app.add_subcommand("vocab", "Place-recognition vocabularies for loop closure: BoW (--loop bow), VLAD (--loop anyloc).");
  vocab->require_subcommand(1);
  auto a = std::make_shared<VocabTrainArgs>();
  CLI::App* train = vocab->add_subcommand(
      "train",
      "Train a BRIEF vocabulary (hierarchical k-majority tree, TF-IDF weights) on the GFTT corners of the images in "
      "the given folders (not recursive, sorted by name), in dlvins's own vocabulary format. Deterministic: the same "
      "images and options give the same file.");
  train->add_option("--images", a->images, "folders of images (PNG, JPG, PGM, BMP, TIFF)")->required()->expected(1, -1);
  train->add_option("--k", a->k, "branches per node")->capture_default_str();
  train->add_option("--levels", a->levels, "depth of the tree (words are its leaves, at most k^levels)")
      ->capture_default_str();
  train->add_option("--out", a->out, "vocabulary file to write")->required();
  train->add_option("--max-corners", a->max_corners, "GFTT corners described per image")->capture_default_str();
  train->add_option("--every", a->every, "use every n-th image of each folder")->capture_default_str();
  train->add_option("--seed", a->seed, "seed of the k-means++ seeding")->capture_default_str();
  train->add_flag("--vlad", a->vlad,
                  "fit VLAD centres (spherical k-means, as AnyLoc) on DINOv2 dense features instead, for --loop anyloc");
  train->add_option("--clusters", a->clusters, "--vlad: centres (AnyLoc: 32)")->capture_default_str();
  train->add_option("--dinov2", a->dinov2, "--vlad: DINOv2 checkpoint (official layout); empty = dinov2_vits14 of the catalog");
  train->add_option("--models-dir", a->models_dir, "--vlad: searched first for the checkpoint");
  train->add_option("--input-width", a->input_width, "--vlad: network input width [px]; 0 = its default (224)");
  train->add_option("--layer", a->layer, "--vlad: block whose facet is the feature (default 10, as loop.anyloc.layer)")
      ->check(CLI::NonNegativeNumber);
  train->add_option("--facet", a->facet, "--vlad: query | key | value | token (default value, as loop.anyloc.facet)");
  train->add_option("--threads", a->threads, "--vlad: network threads")->capture_default_str();
  train->add_option("--max-features", a->max_features, "--vlad: patch features kept for k-means (random sample)")
      ->capture_default_str();
  train->callback([a] { runVocabTrain(*a); });
}

}  // namespace dlvins::app
