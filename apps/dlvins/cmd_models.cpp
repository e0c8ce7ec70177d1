// dlvins models: which checkpoints are known, where they are looked for, and whether they check out.
#include <memory>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "common.h"
#include "dlvins/core/error.h"
#include "dlvins/dnn/model_catalog.h"

namespace dlvins::app {
namespace {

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
  return bad;
}

}  // namespace

void registerModels(CLI::App& app) {
  auto dir = std::make_shared<std::string>();
  CLI::App* cmd = app.add_subcommand(
      "models",
      "List the known learned models (SuperPoint, ALIKED, XFeat, RaCo, LighterGlue, AnyLoc VLAD), where each is looked "
      "for, and verify the files present (tensor names and shapes, sha256); missing ones name their official download "
      "URL. Exits 1 when a present file fails verification.");
  cmd->add_option("--models-dir", *dir, "searched first (then models/ and ../shared/models)");
  cmd->callback([dir] {
    if (const int bad = runModels(*dir))
      throw InputError(fmt::format("{} model file(s) failed verification (see above)", bad), {"", 0, "models"});
  });
}

}  // namespace dlvins::app
