#pragma once
/// \file
/// The models dlvins knows: where each is looked for, its official download URL, and the checks a
/// present file must pass (tensor names / shapes, tensor and element counts, sha256). Torch-free.
///
/// Adding a model = one `ModelInfo` entry in model_catalog.cpp.
///
/// Search order for a model's file (first hit wins): ExtractorOptions.models_dir, then `models/`
/// and `../shared/models` relative to the working directory, then the same two relative to the
/// source tree (DLVINS_SOURCE_DIR). In each root, `files` are tried in order.

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace dlvins::dnn {

struct TensorCheck {
  std::string key;
  std::vector<int64_t> shape;
};

struct ModelInfo {
  std::string name;                           ///< e.g. "xfeat", "aliked-n16"
  std::string description;                    ///< one line
  std::vector<std::string> files;             ///< paths relative to a models root, tried in order
  std::string url;                            ///< official download
  std::string format = "torch";               ///< "torch" (zip checkpoint: keys are checked) or "onnx" (sha256 only)
  std::vector<TensorCheck> checks;            ///< tensors that must be present with these shapes
  int tensor_count = 0;                       ///< exact number of tensors, 0 = not checked
  int64_t element_count = 0;                  ///< total elements, 0 = not checked
  std::map<std::string, std::string> sha256;  ///< known hashes by relative path (official or documented files)
};

/// All known models, in display order.
const std::vector<ModelInfo>& knownModels();
/// InputError (field "model") listing the known names.
const ModelInfo& modelInfo(const std::string& name);

/// The roots searched, in order (duplicates removed; roots that do not exist are kept so that
/// messages can say where the file was looked for).
std::vector<std::filesystem::path> modelRoots(const std::string& models_dir);
/// The first existing candidate file, if any.
std::optional<std::filesystem::path> findModelFile(const ModelInfo& model, const std::string& models_dir);
/// The file, or InputError (field "model") naming every place looked at and the download URL.
/// `options` is the option prefix the message points to ("extractor": field "model" and
/// extractor.models_dir; "matcher": matcher.checkpoint and matcher.models_dir).
std::filesystem::path requireModelFile(const ModelInfo& model, const std::string& models_dir,
                                       const std::string& options = "extractor");

struct ModelCheck {
  bool found = false;
  std::filesystem::path file;
  bool ok = false;            ///< found and every check passed
  std::string sha256;         ///< of the file
  std::string sha256_status;  ///< "match", "MISMATCH", or "unknown" (no known hash)
  int tensors = 0;
  int64_t elements = 0;
  std::vector<std::string> problems;  ///< human-readable failures
};

/// Locates and verifies a model (loads torch checkpoints to check keys and shapes).
ModelCheck verifyModel(const ModelInfo& model, const std::string& models_dir);
/// The hash of `file` listed in a SHA256SUMS beside or above it (up to the models root), if any.
std::optional<std::string> listedSha256(const std::filesystem::path& root, const std::filesystem::path& relative);

}  // namespace dlvins::dnn
