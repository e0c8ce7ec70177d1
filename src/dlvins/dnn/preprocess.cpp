#include "dlvins/dnn/preprocess.h"

#include <ATen/Parallel.h>
#include <fmt/format.h>
#include <torch/cuda.h>
#include <torch/nn/functional.h>

#include "dlvins/core/error.h"

namespace dlvins::dnn {

bool isOfficialPreprocess(const std::string& mode) {
  if (mode == "official") return true;
  if (mode == "letterbox" || mode.empty()) return false;
  throw InputError(fmt::format("unknown pre-processing '{}' (valid: letterbox, official)", mode),
                   {"", 0, "extractor.preprocess"});
}

torch::Tensor preprocess(const std::vector<const Image8U*>& images, const PreprocessSpec& spec, bool official,
                         const torch::Device& device, InputGeometry& g) {
  namespace F = torch::nn::functional;
  if (images.empty()) throw InputError("no image to pre-process", {"", 0, "image"});
  const int w = images[0]->width, h = images[0]->height;
  for (const Image8U* im : images) {
    if (!im || im->empty() || im->width <= 0 || im->height <= 0) throw InputError("empty image", {"", 0, "image"});
    if (im->channels != 1) throw InputError("learned extractors take grey 8-bit images", {"", 0, "image"});
    if (im->width != w || im->height != h) throw InputError("images of a batch differ in size", {"", 0, "image"});
    if (im->pixels.size() != static_cast<size_t>(w) * static_cast<size_t>(h))
      throw InputError("image buffer does not match its size", {"", 0, "image"});
  }
  const int64_t b = static_cast<int64_t>(images.size());
  // Grey bytes -> [B, 1, H, W] float in [0, 1] (one copy, then the layout change on the device).
  torch::Tensor grey = torch::empty({b, 1, h, w}, torch::kUInt8);
  for (int64_t k = 0; k < b; ++k)
    std::memcpy(grey[k].data_ptr(), images[static_cast<size_t>(k)]->pixels.data(), static_cast<size_t>(w) * h);
  torch::Tensor x = grey.to(device).to(torch::kFloat32).div_(255.0f);

  g = InputGeometry{};
  g.width = w;
  g.height = h;
  const auto up = [](int v, int m) { return (v + m - 1) / m * m; };
  if (!official || spec.official == OfficialPreprocess::PadBottomRight) {
    const int grid = official ? spec.official_grid : spec.grid;
    const int pw = up(w, grid) - w, ph = up(h, grid) - h;
    if (pw || ph) x = F::pad(x, F::PadFuncOptions({0, pw, 0, ph}).mode(torch::kConstant).value(0.0));
  } else if (spec.official == OfficialPreprocess::ResizeToGrid) {
    const int grid = spec.official_grid;
    const int nw = w / grid * grid, nh = h / grid * grid;
    if (nw == 0 || nh == 0)
      throw InputError(fmt::format("image {}x{} is smaller than the model's {} px grid", w, h, grid), {"", 0, "image"});
    if (nw != w || nh != h)
      x = F::interpolate(
          x,
          F::InterpolateFuncOptions().size(std::vector<int64_t>{nh, nw}).mode(torch::kBilinear).align_corners(false));
    g.scale_x = static_cast<double>(w) / nw;
    g.scale_y = static_cast<double>(h) / nh;
  } else {  // ReplicatePadCentered
    const int grid = spec.official_grid;
    const int pw = up(w, grid) - w, ph = up(h, grid) - h;
    const int left = pw / 2, top = ph / 2;
    if (pw || ph) x = F::pad(x, F::PadFuncOptions({left, pw - left, top, ph - top}).mode(torch::kReplicate));
    g.offset_x = -left;
    g.offset_y = -top;
  }
  if (spec.channels == 3) x = x.expand({b, 3, x.size(2), x.size(3)}).contiguous();
  g.net_height = static_cast<int>(x.size(2));
  g.net_width = static_cast<int>(x.size(3));
  return x;
}

torch::Device selectDevice(const std::string& name) {
  if (name == "cpu" || name.empty()) return torch::kCPU;
  if (name == "cuda") {
    if (!torch::cuda::is_available())
      throw InputError("device 'cuda' requested but this LibTorch build has no usable CUDA device",
                       {"", 0, "extractor.device"});
    return torch::kCUDA;
  }
  throw InputError(fmt::format("unknown device '{}' (valid: cpu, cuda)", name), {"", 0, "extractor.device"});
}

void checkThreads(int threads, const std::string& field) {
  if (threads < 0) throw InputError("thread count must be >= 0", {"", 0, field});
}

ScopedThreads::ScopedThreads(int threads) {
  const int current = at::get_num_threads();
  if (threads > 0 && current != threads) {
    previous_ = current;
    at::set_num_threads(threads);
  }
}

ScopedThreads::~ScopedThreads() {
  if (previous_ > 0) at::set_num_threads(previous_);
}

}  // namespace dlvins::dnn
