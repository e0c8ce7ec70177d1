// dlvins vocab train and the vocabulary check of dlvins models, run like a user.
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <random>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "dlvins/io/image_io.h"
#include "dlvins/loop/bow/brief_extractor.h"
#include "dlvins/loop/bow/vocabulary.h"
#include "dlvins/sim/renderer.h"
#include "dlvins/sim/world.h"
#include "support/cli_run.h"
#include "support/test_paths.h"
#include "unit/sim/render_test_scene.h"

namespace {

using ::testing::HasSubstr;
namespace t = dlvins::testing;
namespace fs = std::filesystem;

using t::CliRun;
CliRun dlvins(const std::string& args) { return t::runDlvins(args); }

std::string bytes(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// `count` simulator renders (room, seed 41) written as PNGs into `dir`.
void writeRenders(const fs::path& dir, int count, int first) {
  using namespace dlvins;
  const auto path = sim::testing::figureEight(64);
  sim::WorldOptions options;
  options.seed = 41;
  const sim::Renderer renderer(
      sim::World::build(path, options),
      camera::makeCameraModel("pinhole-radtan", 320, 240, {200, 200, 159.5, 119.5, 0, 0, 0, 0}));
  std::vector<float> radiance;
  Image8U image;
  std::mt19937_64 rng(1);
  fs::create_directories(dir);
  for (int i = first; i < first + count; ++i) {
    const SE3 T_W_C = sim::testing::poseAlong(path, static_cast<std::size_t>(4 * i));
    renderer.renderRadiance(std::span<const SE3>(&T_W_C, 1), radiance, nullptr);
    renderer.expose(radiance, sim::PhotometricOptions{}, rng, image);
    io::writePng(image, dir / fmt::format("{:04d}.png", i));
  }
}

TEST(VocabCli, TrainsTheVocabularyTheLibraryTrainsDeterministically) {
  const auto dir = t::makeTempDir("vocab_cli_train");
  writeRenders(dir / "a", 8, 0);
  writeRenders(dir / "b", 4, 8);
  t::writeFile(dir / "a" / "notes.txt", "not an image");
  const std::string images = "--images " + (dir / "a").string() + " " + (dir / "b").string();
  const CliRun r =
      dlvins("vocab train " + images + " --k 5 --levels 3 --max-corners 200 --out " + (dir / "v.dlvbow").string());
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("12 images from 2 folder(s)"));
  const dlvins::loop::Vocabulary v = dlvins::loop::Vocabulary::load(dir / "v.dlvbow");
  EXPECT_EQ(v.k(), 5);
  EXPECT_EQ(v.levels(), 3);
  EXPECT_GT(v.words(), 25u);
  EXPECT_LE(v.words(), 125u);
  EXPECT_THAT(r.out, HasSubstr(fmt::format("{} words", v.words())));

  // The same as the library on the same images (sorted by name, a's then b's).
  const dlvins::loop::BriefExtractor brief;
  std::vector<std::vector<dlvins::loop::BriefDescriptor>> descriptors;
  std::vector<Eigen::Vector2d> px;
  for (int i = 0; i < 12; ++i) {
    descriptors.emplace_back();
    brief.detectAndCompute(dlvins::io::readGrayImage(dir / (i < 8 ? "a" : "b") / fmt::format("{:04d}.png", i)), 200, px,
                           descriptors.back());
  }
  EXPECT_TRUE(v == dlvins::loop::Vocabulary::train(descriptors, 5, 3, 1));

  const CliRun again =
      dlvins("vocab train " + images + " --k 5 --levels 3 --max-corners 200 --out " + (dir / "again.dlvbow").string());
  ASSERT_EQ(again.rc, 0) << again.out;
  EXPECT_EQ(bytes(dir / "v.dlvbow"), bytes(dir / "again.dlvbow"));
}

TEST(VocabCli, HelpNamesTheOptions) {
  const CliRun top = dlvins("--help");
  EXPECT_THAT(top.out, HasSubstr("vocab"));
  const CliRun help = dlvins("vocab train --help");
  EXPECT_EQ(help.rc, 0);
  for (const char* opt : {"--images", "--k", "--levels", "--out", "--max-corners", "--seed"})
    EXPECT_THAT(help.out, HasSubstr(opt));
}

TEST(VocabCli, EmptyOrMissingFolderIsAClearError) {
  const auto dir = t::makeTempDir("vocab_cli_bad");
  fs::create_directories(dir / "empty");
  t::writeFile(dir / "text_only" / "a.txt", "x");
  for (const auto& [folder, says] : {std::pair<std::string, std::string>{"empty", "no images"},
                                     {"text_only", "no images"},
                                     {"missing", "not found"}}) {
    const std::string path = (dir / folder).string();
    const CliRun r = dlvins("vocab train --images " + path + " --out " + (dir / "v.dlvbow").string());
    EXPECT_EQ(r.rc, 1) << r.out;
    EXPECT_THAT(r.out, HasSubstr("error: " + path));
    EXPECT_THAT(r.out, HasSubstr("--images"));
    EXPECT_THAT(r.out, HasSubstr(says));
  }
  EXPECT_FALSE(fs::exists(dir / "v.dlvbow"));
  const CliRun no_out = dlvins("vocab train --images " + (dir / "empty").string());
  EXPECT_NE(no_out.rc, 0) << "usage error (CLI11): " << no_out.out;
  writeRenders(dir / "one", 1, 0);
  const CliRun one = dlvins("vocab train --images " + (dir / "one").string() + " --out " + (dir / "v.dlvbow").string());
  EXPECT_EQ(one.rc, 1) << one.out;
  EXPECT_THAT(one.out, HasSubstr("at least 2 images"));
  const CliRun bad_k =
      dlvins("vocab train --images " + (dir / "one").string() + " --k 1 --out " + (dir / "v.dlvbow").string());
  EXPECT_EQ(bad_k.rc, 1) << bad_k.out;
  EXPECT_THAT(bad_k.out, HasSubstr("field '--k'"));
}

TEST(VocabCli, ModelsChecksTheDefaultVocabulary) {
  const auto dir = t::makeTempDir("vocab_cli_models");
  const fs::path built_vocabulary = fs::path(DLVINS_BINARY_DIR) / "models" / dlvins::loop::kDefaultVocabularyFile;
  EXPECT_TRUE(fs::exists(built_vocabulary)) << "the build makes it (target default_vocabulary)";
  if (fs::exists(built_vocabulary)) {
    const CliRun r = dlvins("models --models-dir " + dir.string());
    EXPECT_THAT(r.out, HasSubstr("bow-vocabulary OK"));
    EXPECT_THAT(r.out, HasSubstr("(match), k 10, levels 5"));
    EXPECT_THAT(r.out, HasSubstr("descriptor brief256"));
  }
  // A corrupt one in the first root searched: reported with its file and problem, exit 1.
  const fs::path bad = dir / dlvins::loop::kDefaultVocabularyFile;
  t::writeFile(bad, std::string("DLVBOWvc\x01\0\0\0\x08brief", 18));  // ends inside the descriptor type
  const CliRun r = dlvins("models --models-dir " + dir.string());
  EXPECT_EQ(r.rc, 1) << r.out;
  EXPECT_THAT(r.out, HasSubstr("bow-vocabulary BAD"));
  EXPECT_THAT(r.out, HasSubstr(bad.string()));
  EXPECT_THAT(r.out, HasSubstr("truncated"));
}

}  // namespace
