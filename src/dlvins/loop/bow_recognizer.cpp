// bow: BoW over BRIEF retrieval (VINS-Fusion's place recognition, our vocabulary and database).
#include <fmt/format.h>

#include "dlvins/core/error.h"
#include "dlvins/dnn/model_catalog.h"
#include "dlvins/loop/bow/bow_database.h"
#include "dlvins/loop/bow/vocabulary.h"
#include "dlvins/loop/loop_closer.h"
#include "dlvins/loop/place_recognizer.h"

namespace dlvins::loop {
namespace {

class BowRecognizer final : public PlaceRecognizer {
 public:
  BowRecognizer(Vocabulary vocabulary, double min_score)
      : vocabulary_(std::make_unique<Vocabulary>(std::move(vocabulary))), database_(*vocabulary_), min_score_(min_score) {}

  std::vector<Candidate> queryAndAdd(std::uint64_t entry, const Image8U&, const DescriptorSet& corners,
                                     std::uint64_t before, std::size_t max_results) override {
    vocabulary_->transform(corners.binary, bow_);
    std::vector<Candidate> out;
    if (before > 0)
      for (const auto& r : database_.query(bow_, max_results, before))
        if (r.score >= min_score_) out.push_back({r.entry, r.score});
    database_.add(entry, bow_);
    return out;
  }

 private:
  std::unique_ptr<Vocabulary> vocabulary_;  ///< the database keeps a reference
  BowDatabase database_;
  double min_score_;
  BowVector bow_;
};

}  // namespace

std::unique_ptr<PlaceRecognizer> makeBowRecognizer(const LoopOptions& o) {
  std::filesystem::path file = o.vocabulary;
  if (file.empty()) {
    const auto found = findDefaultVocabulary(dnn::modelRoots(o.models_dir));
    if (!found)
      throw InputError("no BoW vocabulary found in the model roots (models/, ../shared/models); train one with "
                       "`dlvins vocab train` and pass it with --set loop.vocabulary=FILE",
                       {"", 0, "loop.vocabulary"});
    file = *found;
  }
  return std::make_unique<BowRecognizer>(Vocabulary::load(file), o.min_score);
}

}  // namespace dlvins::loop
