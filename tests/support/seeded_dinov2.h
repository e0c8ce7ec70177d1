#pragma once
/// \file
/// A DINOv2 state dict with the official key names and shapes of `config` and seeded random values
/// (the official weights cannot be had offline): layer norms near 1, layer scales in [0.5, 1.5),
/// matrices scaled by 1/sqrt(fan-in) so activations stay of order 1 through the blocks.
#include <cmath>
#include <cstdint>
#include <string>

#include <torch/torch.h>

#include "dlvins/dnn/checkpoint.h"
#include "dlvins/dnn/dinov2.h"

namespace dlvins::testing {

inline dnn::StateDict seededDinov2(const dnn::Dinov2Config& config, std::uint64_t seed) {
  torch::manual_seed(seed);
  dnn::StateDict d;
  for (const auto& [key, shape] : dnn::dinov2ParameterShapes(config)) {
    const bool vector = shape.size() == 1;
    auto v = vector ? 0.1f * torch::randn(shape) : torch::randn(shape) / std::sqrt(static_cast<float>(shape.back()));
    if (key.find("norm") != std::string::npos && key.find("weight") != std::string::npos) v += 1.0f;
    if (key.find("gamma") != std::string::npos) v = 0.5f + torch::rand(shape);
    d[key] = v;
  }
  return d;
}

}  // namespace dlvins::testing
