// dlvins models: which checkpoints are known, where they are looked for, and whether they check out.
#include <memory>
#include <optional>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "common.h"
#include "dlvins/core/error.h"
#include "dlvins/dnn/model_catalog.h"
#include "dlvins/dnn/sha256.h"
#include "dlvins/loop/bow/vocabulary.h"

namespace dlvins::app {
namespace {

/// The default BoW vocabulary (--loop bow): found, loads, its shape and descriptor type, and its
/// sha256 against a SHA256SUMS in its root. Returns 1 when present but bad.
int checkVocabulary(const std::string& models_dir) {
  const char* label = "bow-vocabulary";
  const char* what = "BRIEF bag-of-words vocabulary for loop closure (--loop bow)";
  std::optional<std::filesystem::path> root;
  for (const auto& r : dnn::modelRoots(models_dir))
    if (loop::findDefaultVocabulary({r})) {
      root = r;
      break;
    }
  if (!root) {
    fmt::print(
        "{:<14} MISSING  {}\n               looked for: {}\n               make it: scripts/train-vocabulary.sh\n",
        label, what, loop::kDefaultVocabularyFile);
    return 0;
  }
  const std::filesystem::path file = *root / loop::kDefaultVocabularyFile;
  std::vector<std::string> problems;
  std::string sha256, sha256_status = "unknown", shape;
  try {
    sha256 = dnn::sha256File(file);
    if (const auto listed = dnn::listedSha256(*root, loop::kDefaultVocabularyFile)) {
      sha256_status = *listed == sha256 ? "match" : "MISMATCH";
      if (*listed != sha256) problems.push_back("sha256 differs from the listed hash " + *listed);
    }
    const loop::Vocabulary v = loop::Vocabulary::load(file);
    shape = fmt::format(", k {}, levels {}, {} words, {} nodes, descriptor {}", v.k(), v.levels(), v.words(), v.nodes(),
                        v.descriptorType());
    if (v.descriptorType() != loop::kBrief256)
      problems.push_back(fmt::format("descriptor type {}, expected {}", v.descriptorType(), loop::kBrief256));
  } catch (const InputError& e) {
    problems.push_back(e.what());
  }
  fmt::print("{:<14} {:<8} {}\n               file: {}\n               sha256 {} ({}){}\n", label,
             problems.empty() ? "OK" : "BAD", what, file.string(), sha256, sha256_status, shape);
  for (const auto& p : problems) fmt::print("               problem: {}\n", p);
  return problems.empty() ? 0 : 1;
}

int runModels(const std::string& models_dir) {
  std::vector<std::string> roots;
  for (const auto& r : dnn::modelRoots(models_dir)) roots.push_back(r.string());
  fmt::print("model roots searched, in order: {}\n\n", fmt::join(roots, ", "));
  int bad = 0;
  for (const auto& m : dnn::knownModels()) {
    const dnn::ModelCheck c = dnn::verifyModel(m, models_dir);
    if (!c.found) {
      fmt::print("{:<14} MISSING  {}\n               looked for: {}\n               download: {}\n", m.name,
                 m.description, fmt::join(m.files, ", "), m.url);
      continue;
    }
    fmt::print("{:<14} {:<8} {}\n               file: {}\n               sha256 {} ({})", m.name, c.ok ? "OK" : "BAD",
               m.description, c.file.string(), c.sha256, c.sha256_status);
    if (c.tensors) fmt::print(", {} tensors, {} elements", c.tensors, c.elements);
    fmt::print("\n");
    for (const auto& p : c.problems) fmt::print("               problem: {}\n", p);
    if (!c.ok) ++bad;
  }
  return bad + checkVocabulary(models_dir);
}

}  // namespace

void registerModels(CLI::App& app) {
  auto dir = std::make_shared<std::string>();
  CLI::App* cmd = app.add_subcommand(
      "models",
      "List the known learned models (SuperPoint, ALIKED, XFeat, RaCo, LighterGlue, AnyLoc VLAD) and the default BoW "
      "vocabulary, where each is looked for, and verify the files present (tensor names and shapes, sha256; the "
      "vocabulary's format, k, levels, words and descriptor type); missing ones name their official download URL. "
      "Exits 1 when a present file fails verification.");
  cmd->add_option("--models-dir", *dir, "searched first (then models/ and ../shared/models)");
  cmd->callback([dir] {
    if (const int bad = runModels(*dir))
      throw InputError(fmt::format("{} model file(s) failed verification (see above)", bad), {"", 0, "models"});
  });
}

}  // namespace dlvins::app
