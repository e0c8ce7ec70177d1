#pragma once
/// \file
/// Registers the learned extractors (xfeat, ...) in frontend's extractor registry. Torch-free:
/// the pipeline and the CLI call this before `frontend::makeExtractor`.

namespace dlvins::dnn {

/// Idempotent. Registered names: xfeat, superpoint, aliked, raco. Factories resolve the checkpoint through
/// model_catalog.h (ExtractorOptions.models_dir, models/, ../shared/models).
void registerLearnedExtractors();

}  // namespace dlvins::dnn
