// DINOv2 against the official implementation (fixtures made by tools/fixtures/dinov2_reference.py
// from facebookresearch/dinov2 with a small configuration: interpolated positional embedding, the
// facets AnyLoc reads, the final norm), the official ViT-S/14 layout at full size, and the errors
// of misshapen or incomplete checkpoints.
#include <cstddef>
#include <cmath>
#include <random>

#include <c10/core/InferenceMode.h>
#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "dlvins/config/aggregate_fields.h"
#include "dlvins/config/option_registry.h"
#include "dlvins/core/error.h"
#include "dlvins/dnn/checkpoint.h"
#include "dlvins/dnn/dinov2.h"
#include "dlvins/dnn/model_catalog.h"
#include "support/seeded_dinov2.h"
#include "support/test_paths.h"

namespace {

namespace fs = std::filesystem;
namespace t = dlvins::testing;
using dlvins::Image8U;
using dlvins::InputError;
using dlvins::dnn::Dinov2;
using dlvins::dnn::Dinov2Config;
using dlvins::dnn::Dinov2Options;
using dlvins::dnn::StateDict;
using ::testing::HasSubstr;

fs::path fixtureDir() { return t::sourceDir() / "tests/data/dinov2"; }
fs::path smallModel() { return fixtureDir() / "small_dinov2.pth"; }

const StateDict& io() {
  static const StateDict d = dlvins::dnn::loadCheckpoint(fixtureDir() / "small_io.pth");
  return d;
}

Image8U toImage(const torch::Tensor& grey) {
  Image8U im;
  im.height = static_cast<int>(grey.size(0));
  im.width = static_cast<int>(grey.size(1));
  const auto c = grey.contiguous();
  im.pixels.assign(c.data_ptr<std::uint8_t>(), c.data_ptr<std::uint8_t>() + c.numel());
  return im;
}

/// Options of the fixture's model: its heads and layer, the image at its own size.
Dinov2Options smallOptions(const std::string& facet, bool normalize) {
  Dinov2Options o;
  o.heads = static_cast<int>(io().at("heads").item<int64_t>());
  o.layer = static_cast<int>(io().at("layer").item<int64_t>());
  o.facet = facet;
  o.input_width = 0;
  o.normalize = normalize;
  return o;
}

float maxDiff(const std::vector<float>& ours, const torch::Tensor& ref) {
  const auto r = ref.to(torch::kFloat32).contiguous();
  EXPECT_EQ(static_cast<int64_t>(ours.size()), r.numel());
  if (static_cast<int64_t>(ours.size()) != r.numel()) return 1e9f;
  const auto o = torch::from_blob(const_cast<float*>(ours.data()), r.sizes(), torch::kFloat32);
  return (o - r).abs().max().item<float>();
}

TEST(Dinov2, FacetsMatchUpstreamOnNonSquareGrids) {
  for (const std::string facet : {"query", "key", "value", "token"}) {
    const auto raw = Dinov2::load(smallModel(), smallOptions(facet, false));
    const auto unit = Dinov2::load(smallModel(), smallOptions(facet, true));
    for (int i = 0; i < 2; ++i) {
      SCOPED_TRACE(fmt::format("{} image {}", facet, i));
      const auto grey = io().at(fmt::format("image{}", i));
      const auto ref = io().at(fmt::format("{}{}", facet, i));
      std::vector<float> out;
      int rows = 0, cols = 0;
      raw->patchFeatures(toImage(grey), out, rows, cols);
      EXPECT_EQ(rows, grey.size(0) / 14);
      EXPECT_EQ(cols, grey.size(1) / 14);
      EXPECT_LT(maxDiff(out, ref), 1e-4f);
      // AnyLoc's F.normalize of the same rows
      unit->patchFeatures(toImage(grey), out, rows, cols);
      EXPECT_LT(
          maxDiff(out, torch::nn::functional::normalize(ref, torch::nn::functional::NormalizeFuncOptions().dim(1))),
          1e-5f);
    }
  }
}

TEST(Dinov2, FinalNormAndInterpolatedPositionsMatchUpstream) {
  auto net = Dinov2::load(smallModel(), smallOptions("value", false));
  EXPECT_EQ(net->config().width, 32);
  EXPECT_EQ(net->config().depth, 3);
  EXPECT_EQ(net->config().pos_grid, 37);
  EXPECT_EQ(net->config().mlp_hidden, 128);
  for (int i = 0; i < 2; ++i) {
    SCOPED_TRACE(fmt::format("image {}", i));
    const auto grey = io().at(fmt::format("image{}", i));
    const int h = static_cast<int>(grey.size(0)), w = static_cast<int>(grey.size(1));
    // torchvision ToTensor + Normalize(ImageNet) of the RGB-replicated grey image
    const auto x = grey.to(torch::kFloat32).div(255.0f).expand({3, h, w});
    const auto mean = torch::tensor({0.485f, 0.456f, 0.406f}).view({3, 1, 1});
    const auto std = torch::tensor({0.229f, 0.224f, 0.225f}).view({3, 1, 1});
    const auto input = ((x - mean) / std).contiguous();
    std::vector<float> facet, norm, pos;
    Dinov2::Outputs o;
    o.facet = &facet;
    o.final_norm = &norm;
    o.pos_embed = &pos;
    net->forward(input.data_ptr<float>(), h, w, o);
    EXPECT_LT(maxDiff(pos, io().at(fmt::format("pos{}", i))), 1e-5f);
    EXPECT_LT(maxDiff(norm, io().at(fmt::format("norm{}", i))), 1e-4f);
    EXPECT_LT(maxDiff(facet, io().at(fmt::format("value{}", i))), 1e-4f);
  }
}

TEST(Dinov2, RegisterTokensAsUpstream) {
  // The fixture's weights plus 2 register tokens (the *_reg checkpoints' layout): registers follow
  // the class token, without a position.
  StateDict d = dlvins::dnn::loadCheckpoint(smallModel());
  d["register_tokens"] = io().at("reg.register_tokens");
  const auto file = t::makeTempDir("dinov2_reg") / "small_reg.pth";
  dlvins::dnn::saveCheckpoint(d, file);
  auto net = Dinov2::load(file, smallOptions("value", false));
  EXPECT_EQ(net->config().registers, 2);
  const auto grey = io().at("image0");
  std::vector<float> out;
  int rows = 0, cols = 0;
  net->patchFeatures(toImage(grey), out, rows, cols);
  EXPECT_LT(maxDiff(out, io().at("reg.value0")), 1e-4f);
  const int h = static_cast<int>(grey.size(0)), w = static_cast<int>(grey.size(1));
  const auto x = grey.to(torch::kFloat32).div(255.0f).expand({3, h, w});
  const auto input = ((x - torch::tensor({0.485f, 0.456f, 0.406f}).view({3, 1, 1})) /
                      torch::tensor({0.229f, 0.224f, 0.225f}).view({3, 1, 1}))
                         .contiguous();
  std::vector<float> norm;
  Dinov2::Outputs o;
  o.final_norm = &norm;
  net->forward(input.data_ptr<float>(), h, w, o);
  EXPECT_LT(maxDiff(norm, io().at("reg.norm0")), 1e-4f);
}

TEST(Dinov2, InputSizeKeepsAspectAndCropsToPatches) {
  Dinov2Options o = smallOptions("value", true);
  o.input_width = 224;
  const auto net = Dinov2::load(smallModel(), o);
  EXPECT_EQ(net->inputSize(752, 480), std::make_pair(224, 140));  // floor(480 * 224 / 752) = 142 -> 140
  EXPECT_EQ(net->inputSize(224, 224), std::make_pair(224, 224));
  EXPECT_EQ(net->inputSize(512, 1024), std::make_pair(224, 448));
  EXPECT_THROW(net->inputSize(752, 40), InputError);  // 11 rows after resizing: no patch row
  o.input_width = 0;
  EXPECT_EQ(Dinov2::load(smallModel(), o)->inputSize(752, 480), std::make_pair(742, 476));
  // A resized image runs: 16 x 10 patches of unit features.
  Image8U im;
  im.width = 752;
  im.height = 480;
  im.pixels.resize(752 * 480);
  std::mt19937 rng(3);
  for (auto& p : im.pixels) p = static_cast<std::uint8_t>(rng() & 0xff);
  std::vector<float> out;
  int rows = 0, cols = 0;
  o.input_width = 224;
  Dinov2::load(smallModel(), o)->patchFeatures(im, out, rows, cols);
  ASSERT_EQ(rows, 10);
  ASSERT_EQ(cols, 16);
  ASSERT_EQ(out.size(), 160u * 32u);
  for (int r = 0; r < 160; ++r) {
    double s = 0.0;
    for (int k = 0; k < 32; ++k)
      s += out[static_cast<std::size_t>(r * 32 + k)] * out[static_cast<std::size_t>(r * 32 + k)];
    ASSERT_NEAR(s, 1.0, 1e-5);
  }
}

/// A ViT-S/14 state dict with the official names and shapes, seeded random values.
StateDict fullSizeViTS() { return t::seededDinov2(Dinov2Config{}, 11); }

TEST(Dinov2, FullSizeViTS14LayoutLoadsAndRuns) {
  const auto dir = t::makeTempDir("dinov2");
  const auto file = dir / "dinov2" / "dinov2_vits14_pretrain.pth";
  fs::create_directories(file.parent_path());
  const StateDict sd = fullSizeViTS();
  int64_t elements = 0;
  for (const auto& [k, v] : sd) elements += v.numel();
  // upstream vit_small(patch_size=14, img_size=518, init_values=1.0, block_chunks=0).state_dict()
  EXPECT_EQ(sd.size(), 175u);
  EXPECT_EQ(elements, 22'056'576);
  dlvins::dnn::saveCheckpoint(sd, file);

  // The catalog entry (`dlvins models`) accepts the layout and finds the file under models/dinov2/.
  const auto check = dlvins::dnn::verifyModel(dlvins::dnn::modelInfo("dinov2_vits14"), dir.string());
  EXPECT_TRUE(check.ok) << (check.problems.empty() ? "" : check.problems[0]);
  EXPECT_EQ(check.tensors, 175);
  EXPECT_EQ(Dinov2::resolveCheckpoint("", dir.string(), "loop.dinov2"), file);

  const auto net = Dinov2::load(file, Dinov2Options{});
  EXPECT_EQ(net->config().width, 384);
  EXPECT_EQ(net->config().depth, 12);
  EXPECT_EQ(net->config().heads, 6);
  EXPECT_EQ(net->config().pos_grid, 37);
  EXPECT_EQ(net->featureDim(), 384);
  Image8U im;
  im.width = 224;
  im.height = 168;
  im.pixels.resize(224 * 168);
  std::mt19937 rng(4);
  for (auto& p : im.pixels) p = static_cast<std::uint8_t>(rng() & 0xff);
  std::vector<float> out;
  int rows = 0, cols = 0;
  net->patchFeatures(im, out, rows, cols);
  EXPECT_EQ(rows, 12);
  EXPECT_EQ(cols, 16);
  ASSERT_EQ(out.size(), 192u * 384u);
  for (float v : out) ASSERT_TRUE(std::isfinite(v));

  // Stopping after block 10 (what patchFeatures does) gives the facet a full pass gives.
  std::vector<float> input(3u * 168u * 224u);
  for (auto& v : input) v = std::normal_distribution<float>()(rng);
  std::vector<float> early, full, norm;
  Dinov2::Outputs a;
  a.facet = &early;
  net->forward(input.data(), 168, 224, a);
  Dinov2::Outputs b;
  b.facet = &full;
  b.final_norm = &norm;
  net->forward(input.data(), 168, 224, b);
  EXPECT_EQ(early, full);
  EXPECT_EQ(norm.size(), full.size());
}

/// The small fixture's state dict with `edit` applied, saved to a temp file.
fs::path editedCheckpoint(const std::string& tag, const std::function<void(StateDict&)>& edit) {
  StateDict d = dlvins::dnn::loadCheckpoint(smallModel());
  edit(d);
  const auto file = t::makeTempDir("dinov2_bad") / (tag + ".pth");
  dlvins::dnn::saveCheckpoint(d, file);
  return file;
}

void expectError(const fs::path& file, const Dinov2Options& o, const std::string& field, const std::string& text) {
  try {
    Dinov2::load(file, o);
    ADD_FAILURE() << "no InputError for " << field;
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().file, file.string());
    EXPECT_EQ(e.where().field, field);
    EXPECT_THAT(e.what(), HasSubstr(text));
  }
}

TEST(Dinov2, MissingOrMisshapenTensorsNameFileAndKey) {
  const auto o = smallOptions("value", true);
  expectError(editedCheckpoint("missing", [](StateDict& d) { d.erase("blocks.2.attn.qkv.weight"); }), o,
              "blocks.2.attn.qkv.weight", "no tensor of this name");
  expectError(editedCheckpoint("shape",
                               [](StateDict& d) {
                                 d["blocks.1.mlp.fc2.weight"] = torch::zeros({32, 64});
                               }),
              o, "blocks.1.mlp.fc2.weight", "expected [32, 128]");
  expectError(editedCheckpoint("norm", [](StateDict& d) { d.erase("norm.bias"); }), o, "norm.bias",
              "no tensor of this name");
  expectError(editedCheckpoint("pos",
                               [](StateDict& d) {
                                 d["pos_embed"] = torch::zeros({1, 1 + 37 * 36, 32});
                               }),
              o, "pos_embed", "not a square grid");
  expectError(editedCheckpoint("nopatch", [](StateDict& d) { d.erase("patch_embed.proj.weight"); }), o,
              "patch_embed.proj.weight", "no tensor of this name");
  expectError(editedCheckpoint("chunked",
                               [](StateDict& d) {
                                 StateDict c;
                                 for (auto& [k, v] : d)
                                   c[k.rfind("blocks.", 0) == 0 ? "blocks.0." + k.substr(7) : k] = v;
                                 d = c;
                               }),
              o, "blocks.0.norm1.weight", "no transformer block");
}

TEST(Dinov2, OptionsThatDoNotFitTheFileNameTheOption) {
  Dinov2Options o = smallOptions("value", true);
  o.layer = 3;  // the fixture has blocks 0..2
  expectError(smallModel(), o, "layer", "outside the checkpoint's blocks 0..2");
  o = smallOptions("value", true);
  o.facet = "attention";
  expectError(smallModel(), o, "facet", "unknown facet");
  o = smallOptions("value", true);
  o.heads = 5;
  expectError(smallModel(), o, "heads", "do not divide the width 32");
  o = smallOptions("value", true);
  o.heads = 0;  // 32 is not a multiple of 64: the heads must be given
  expectError(smallModel(), o, "heads", "not a multiple of 64");
  o = smallOptions("value", true);
  o.input_width = 100;
  expectError(smallModel(), o, "input_width", "not a multiple of the patch size 14");
  EXPECT_THROW(Dinov2::load(fixtureDir() / "absent.pth", Dinov2Options{}), InputError);
}

TEST(Dinov2, OptionsAreDescribedAndValidated) {
  using dlvins::config::aggregateFieldCount;
  using dlvins::config::describedFieldCount;
  // Dinov2Options is not an aggregate (out-of-line special members, against a GCC 12 false
  // positive): its fields are counted on a mirror of its layout, which must stay its size and
  // member for member its order (a field added there and not here changes the size).
  struct Mirror {
    int input_width;
    int layer;
    std::string facet;
    int heads;
    int threads;
    bool normalize;
  };
  static_assert(sizeof(Mirror) == sizeof(Dinov2Options), "Dinov2Options changed: update the mirror and describe it");
  static_assert(offsetof(Mirror, normalize) == offsetof(Dinov2Options, normalize));
  static_assert(offsetof(Mirror, facet) == offsetof(Dinov2Options, facet));
  EXPECT_EQ(describedFieldCount<Dinov2Options>(), aggregateFieldCount<Mirror>());
  EXPECT_NO_THROW(dlvins::config::validateOptions("loop.dinov2", Dinov2Options{}));
  Dinov2Options o;
  o.input_width = 230;
  EXPECT_THROW(dlvins::config::validateOptions("loop.dinov2", o), InputError);
  o = Dinov2Options{};
  o.facet = "attn";
  EXPECT_THROW(dlvins::config::validateOptions("loop.dinov2", o), InputError);
}

}  // namespace
