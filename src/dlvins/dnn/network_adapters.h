#pragma once
/// \file
/// `KeypointNetwork` adapters of the SuperPoint, ALIKED and RaCo networks (thin wrappers: the
/// networks keep their own APIs, see superpoint.h, aliked.h, raco.h). Internal to dnn/.
///
/// Each `detect` returns every candidate of each image, best first (the LearnedExtractor adapter
/// drops those in the padding / mask and caps); `with_descriptors = false` skips the descriptor
/// head (the LK frontends' path). Only the CPU is supported by ALIKED and RaCo.
///  - SuperPoint: MagicLeap post-processing (threshold 0.015, NMS 4, border 4); describe samples the
///    coarse descriptor map of the last detect.
///  - ALIKED: DKD in the official threshold mode (scores_th 0.2, n_limit 5000); describe runs SDDH at
///    the given keypoints on the last encoder output.
///  - RaCo: NMS + top-k (`kRacoCandidates`) with covariances; descriptors from ALIKED-n16's SDDH at
///    RaCo's keypoints, as the official matching demo (the ALIKED encoder runs only when
///    descriptors are asked for).

#include <filesystem>
#include <memory>
#include <string>

#include "dlvins/dnn/network.h"

namespace dlvins::dnn {

/// Candidates RaCo keeps per image (its top-k has to be bounded; the official default is 512).
inline constexpr int kRacoCandidates = 2048;

std::unique_ptr<KeypointNetwork> makeSuperPointNetwork(const std::filesystem::path& file);
/// `model` = "aliked-t16" | "aliked-n16" | "aliked-n16rot" | "aliked-n32".
std::unique_ptr<KeypointNetwork> makeAlikedNetwork(const std::string& model, const std::filesystem::path& file);
/// `describer_file` = the aliked-n16 checkpoint, empty when no descriptors will be requested.
std::unique_ptr<KeypointNetwork> makeRacoNetwork(const std::filesystem::path& file,
                                                 const std::filesystem::path& describer_file);

}  // namespace dlvins::dnn
