#include "dlvins/dnn/model_catalog.h"

#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "dlvins/core/error.h"
#include "dlvins/dnn/aliked.h"
#include "dlvins/dnn/checkpoint.h"
#include "dlvins/dnn/dinov2.h"
#include "dlvins/dnn/raco.h"
#include "dlvins/dnn/sha256.h"
#include "dlvins/dnn/xfeat.h"

namespace dlvins::dnn {
namespace {

namespace fs = std::filesystem;

std::vector<TensorCheck> xfeatChecks() {
  std::vector<TensorCheck> out;
  for (auto& [k, s] : XFeat::parameterShapes()) out.push_back({k, s});
  return out;
}

ModelInfo aliked(const std::string& variant, int64_t elements, const std::string& sha) {
  ModelInfo m;
  m.name = "aliked-" + variant;
  m.description = "ALIKED " + variant + " (Zhao et al. 2023), official checkpoint";
  m.files = {"aliked/aliked-" + variant + ".pth", "aliked-" + variant + ".pth"};
  m.url = "https://github.com/Shiaoming/ALIKED/raw/main/models/aliked-" + variant + ".pth";
  for (const auto& t : alikedTensorSpecs(alikedConfig(m.name))) m.checks.push_back({t.key, t.shape});
  m.tensor_count = 76;
  m.element_count = elements;
  m.sha256 = {{"aliked/aliked-" + variant + ".pth", sha}};
  return m;
}

ModelInfo lightglue(const std::string& features, const std::string& what, int input_dim, bool scale_ori) {
  ModelInfo m;
  m.name = features + "_lightglue";
  m.description = "LightGlue for " + what + " (Lindenberger et al. 2023), official v0.1_arxiv weights";
  m.files = {"lightglue/" + features + "_lightglue.pth", features + "_lightglue.pth",
             "lightglue/" + features + "_lightglue_v0-1_arxiv.pth"};
  m.url = "https://github.com/cvg/LightGlue/releases/download/v0.1_arxiv/" + features + "_lightglue.pth";
  m.checks = {{"posenc.Wr.weight", {32, scale_ori ? 4 : 2}},
              {"self_attn.0.Wqkv.weight", {768, 256}},
              {"cross_attn.8.to_qk.weight", {256, 256}},
              {"log_assignment.8.final_proj.weight", {256, 256}},
              {"token_confidence.7.token.0.weight", {1, 256}}};
  if (input_dim != 256) m.checks.push_back({"input_proj.weight", {256, input_dim}});
  return m;
}

std::vector<ModelInfo> buildCatalog() {
  std::vector<ModelInfo> c;
  {
    ModelInfo m;
    m.name = "superpoint";
    m.description = "SuperPoint v1 (DeTone et al. 2018), MagicLeap weights (non-commercial licence)";
    m.files = {"superpoint/superpoint_v1.pth", "superpoint_v1.pth"};
    m.url = "https://github.com/magicleap/SuperPointPretrainedNetwork/raw/master/weights/superpoint_v1.pth";
    m.checks = {
        {"conv1a.weight", {64, 1, 3, 3}}, {"convPb.weight", {65, 256, 1, 1}}, {"convDb.weight", {256, 256, 1, 1}}};
    m.tensor_count = 24;
    m.element_count = 1300865;
    c.push_back(m);
  }
  // Hashes of the official files (byte-identical to upstream, see ../shared/models/PROVENANCE.md).
  c.push_back(aliked("t16", 192588, "56782336919db220144a884e710e2b6af13b3b8f8da15b915a239078ab471085"));
  c.push_back(aliked("n16", 678324, "5be8704840ed662d9d8c561bf7279c222092674e7eb05fd0feab94899e9d82f2"));
  c.push_back(aliked("n16rot", 678324, "ddf3abbf38e86f6a74540d214e1a9712c54b2d8551abc864542199f2347d7332"));
  c.push_back(aliked("n32", 980468, "055283fd1624d3ab46a05c3b617b1a79a3f28d1f551737eef2d653e8c8232890"));
  {
    ModelInfo m;
    m.name = "xfeat";
    m.description = "XFeat (Potje et al. 2024): official xfeat.pt, or the BN-fused export of it";
    m.files = {"xfeat/xfeat.pt", "xfeat.pt", "xfeat/xfeat_bnfused_from_onnx.pt"};
    m.url = "https://github.com/verlab/accelerated_features/raw/main/weights/xfeat.pt";
    m.checks = xfeatChecks();
    m.sha256 = {
        {"xfeat/xfeat_bnfused_from_onnx.pt", "e2db5c867528e9f38bf5605b8400dc47132e94caf299db786ef38b9066cbafbe"}};
    c.push_back(m);
  }
  {
    ModelInfo m;
    m.name = "raco";
    m.description = "RaCo (cvg), official checkpoint";
    m.files = {"raco/raco.pth", "raco.pth"};
    m.url = "https://github.com/cvg/RaCo/releases (v1.0.0 asset raco.pth)";
    // The official file holds RaCo in `self.model` (prefix "model."); the ranker head is optional.
    for (const auto& t : racoTensorSpecs(false)) m.checks.push_back({"model." + t.key, t.shape});
    c.push_back(m);
  }
  // cvg/LightGlue release v0.1_arxiv: 9 layers, width 256, 4 heads, input 256 (superpoint) or 128.
  c.push_back(lightglue("superpoint", "SuperPoint", 256, false));
  c.push_back(lightglue("aliked", "ALIKED", 128, false));
  c.push_back(lightglue("disk", "DISK", 128, false));
  c.push_back(lightglue("sift", "SIFT (positional input with scale and orientation)", 128, true));
  // RaCo keypoints with ALIKED descriptors: cvg/LightGlue at 1fd587b does not list it; assumed to
  // be a release asset of the same tag with ALIKED's configuration (input 128).
  c.push_back(lightglue("raco_aliked", "RaCo keypoints + ALIKED descriptors (assumed ALIKED's config)", 128, false));
  {
    ModelInfo m;
    m.name = "xfeat-lighterglue";
    m.description = "LighterGlue for XFeat (verlab; 6 layers, width 96); the ONNX export holds only 3 of 6 layers";
    m.files = {"xfeat/xfeat-lighterglue.pt", "xfeat-lighterglue.pt", "xfeat/lighterglue_first3of6layers.onnx"};
    m.url = "https://github.com/verlab/accelerated_features/raw/main/weights/xfeat-lighterglue.pt";
    // No key checks: the official .pt is not available here to confirm its key prefix
    // (modules/lighterglue.py strips "matcher."); the loader accepts both and checks shapes.
    m.sha256 = {
        {"xfeat/lighterglue_first3of6layers.onnx", "a721f366f54b20328fa98c799cc31478edb1c31f0c941528df3d363c3753760d"}};
    c.push_back(m);
  }
  {
    ModelInfo m;
    m.name = "dinov2_vits14";
    m.description = "DINOv2 ViT-S/14 (Oquab et al. 2023), official backbone (AnyLoc's dense features, --loop anyloc)";
    m.files = {"dinov2/dinov2_vits14_pretrain.pth", "dinov2_vits14_pretrain.pth"};
    m.url = "https://dl.fbaipublicfiles.com/dinov2/dinov2_vits14/dinov2_vits14_pretrain.pth";
    for (const auto& [k, s] : dinov2ParameterShapes(Dinov2Config{})) m.checks.push_back({k, s});
    m.tensor_count = 175;          // 5 + 12 blocks x 14 + norm.{weight,bias}
    m.element_count = 22'056'576;  // upstream vit_small(patch 14, img 518, layer scale), mask_token included
    c.push_back(m);
  }
  {
    ModelInfo m;
    m.name = "anyloc-vlad";
    m.description = "AnyLoc VLAD vocabulary (DINOv2 ViT-G/14, layer 31 value, 32 clusters, urban)";
    m.files = {"anyloc_vlad/dinov2_vitg14_l31_value_c32/urban/c_centers.pt"};
    m.url =
        "https://github.com/AnyLoc/Revisit-Anything (cache/vocabulary/dinov2_vitg14/l31_value_c32/urban/c_centers.pt)";
    m.format = "file";  // a bare tensor saved by a newer torch: sha256 only
    m.sha256 = {{"anyloc_vlad/dinov2_vitg14_l31_value_c32/urban/c_centers.pt",
                 "a684e571f05c85c804e7301547d8620c28ae759e824adb9ac88294b080feaba0"}};
    c.push_back(m);
  }
  return c;
}

std::string normal(const fs::path& p) { return p.lexically_normal().generic_string(); }

}  // namespace

const std::vector<ModelInfo>& knownModels() {
  static const std::vector<ModelInfo> catalog = buildCatalog();
  return catalog;
}

const ModelInfo& modelInfo(const std::string& name) {
  std::vector<std::string> names;
  for (const auto& m : knownModels()) {
    if (m.name == name) return m;
    names.push_back(m.name);
  }
  throw InputError(fmt::format("unknown model '{}' (known: {})", name, fmt::join(names, ", ")), {"", 0, "model"});
}

std::vector<fs::path> modelRoots(const std::string& models_dir) {
  std::vector<fs::path> roots;
  if (!models_dir.empty()) roots.emplace_back(models_dir);
  roots.emplace_back("models");
  roots.emplace_back("../shared/models");
#ifdef DLVINS_SOURCE_DIR
  roots.push_back(fs::path(DLVINS_SOURCE_DIR) / "models");
  roots.push_back(fs::path(DLVINS_SOURCE_DIR) / "../shared/models");
#endif
#ifdef DLVINS_BINARY_DIR
  roots.push_back(fs::path(DLVINS_BINARY_DIR) / "models");  // files the build makes (the BoW vocabulary)
#endif
  std::vector<fs::path> unique;
  std::vector<std::string> seen;
  for (const auto& r : roots) {
    std::error_code ec;
    auto abs = fs::weakly_canonical(fs::absolute(r, ec), ec);
    const std::string key = ec ? normal(r) : normal(abs);
    if (std::find(seen.begin(), seen.end(), key) != seen.end()) continue;
    seen.push_back(key);
    unique.push_back(r);
  }
  return unique;
}

std::optional<fs::path> findModelFile(const ModelInfo& model, const std::string& models_dir) {
  for (const auto& root : modelRoots(models_dir))
    for (const auto& rel : model.files) {
      std::error_code ec;
      if (fs::is_regular_file(root / rel, ec)) return root / rel;
    }
  return std::nullopt;
}

fs::path requireModelFile(const ModelInfo& model, const std::string& models_dir, const std::string& options) {
  if (auto f = findModelFile(model, models_dir)) return *f;
  std::vector<std::string> looked;
  for (const auto& root : modelRoots(models_dir))
    for (const auto& rel : model.files) looked.push_back((root / rel).string());
  throw InputError(fmt::format("checkpoint for model '{}' not found (looked for {}); download it from {} into "
                               "models/, or pass --models-dir DIR (or --set {}.models_dir=DIR)",
                               model.name, fmt::join(looked, ", "), model.url, options),
                   {"", 0, options == "extractor" ? "model" : options + ".checkpoint"});
}

std::optional<std::string> listedSha256(const fs::path& root, const fs::path& relative) {
  std::ifstream in(root / "SHA256SUMS");
  if (!in) return std::nullopt;
  const std::string want = normal(relative);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ss(line);
    std::string hash, name;
    if (!(ss >> hash >> name)) continue;
    if (!name.empty() && name[0] == '*') name.erase(0, 1);
    if (normal(name) == want) return hash;
  }
  return std::nullopt;
}

ModelCheck verifyModel(const ModelInfo& model, const std::string& models_dir) {
  ModelCheck r;
  fs::path root, rel;
  for (const auto& rt : modelRoots(models_dir)) {
    for (const auto& candidate : model.files) {
      std::error_code ec;
      if (fs::is_regular_file(rt / candidate, ec)) {
        root = rt;
        rel = candidate;
        break;
      }
    }
    if (!rel.empty()) break;
  }
  if (rel.empty()) {
    r.problems.push_back("not found; download from " + model.url);
    return r;
  }
  r.found = true;
  r.file = root / rel;
  try {
    r.sha256 = sha256File(r.file);
  } catch (const InputError& e) {
    r.problems.push_back(e.what());
    return r;
  }
  std::optional<std::string> expected;
  if (const auto it = model.sha256.find(normal(rel)); it != model.sha256.end()) expected = it->second;
  if (!expected) expected = listedSha256(root, rel);
  if (!expected)
    r.sha256_status = "unknown";
  else if (*expected == r.sha256)
    r.sha256_status = "match";
  else {
    r.sha256_status = "MISMATCH";
    r.problems.push_back("sha256 differs from the known hash " + *expected);
  }
  if (model.format == "torch" && r.file.extension() != ".onnx") {
    try {
      const StateDict dict = loadCheckpoint(r.file);
      r.tensors = static_cast<int>(dict.size());
      for (const auto& [k, t] : dict) r.elements += t.numel();
      for (const auto& c : model.checks) {
        try {
          requireTensor(dict, c.key, c.shape, r.file);
        } catch (const InputError& e) {
          r.problems.push_back(e.what());
        }
      }
      if (model.tensor_count && r.tensors != model.tensor_count)
        r.problems.push_back(fmt::format("{} tensors, expected {}", r.tensors, model.tensor_count));
      if (model.element_count && r.elements != model.element_count)
        r.problems.push_back(fmt::format("{} elements, expected {}", r.elements, model.element_count));
    } catch (const InputError& e) {
      r.problems.push_back(e.what());
    }
  }
  r.ok = r.problems.empty();
  return r;
}

}  // namespace dlvins::dnn
