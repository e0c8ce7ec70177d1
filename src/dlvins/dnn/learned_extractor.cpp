#include "dlvins/dnn/learned_extractor.h"

#include <c10/core/InferenceMode.h>
#include <fmt/format.h>

#include "dlvins/core/error.h"

namespace dlvins::dnn {

LearnedExtractor::LearnedExtractor(std::unique_ptr<KeypointNetwork> network, const frontend::ExtractorOptions& options,
                                   int warmup_width, int warmup_height)
    : network_(std::move(network)), options_(options), device_(selectDevice(options.device)) {
  official_ = isOfficialPreprocess(options.preprocess);
  checkThreads(options.threads, "extractor.threads");
  network_->to(device_);
  if (warmup_width > 0 && warmup_height > 0) {
    Image8U zero;
    zero.width = warmup_width;
    zero.height = warmup_height;
    zero.pixels.assign(static_cast<size_t>(warmup_width) * warmup_height, 0);
    extract(zero, 16, nullptr);
  }
}

LearnedExtractor::~LearnedExtractor() = default;

std::string LearnedExtractor::name() const { return network_->name(); }

frontend::Keypoints LearnedExtractor::extract(const Image8U& image, int max_keypoints, const frontend::Mask* mask) {
  return extractBatch({&image}, max_keypoints, {mask}).front();
}

std::vector<frontend::Keypoints> LearnedExtractor::extractBatch(const std::vector<const Image8U*>& images,
                                                                int max_keypoints,
                                                                const std::vector<const frontend::Mask*>& masks) {
  const ScopedThreads threads(options_.threads);
  if (!masks.empty() && masks.size() != images.size())
    throw InputError("one mask per image (or none) expected", {"", 0, "mask"});
  std::vector<frontend::Keypoints> out(images.size());
  if (images.empty()) return out;
  // Images of another size than the first run on their own.
  for (const Image8U* im : images)
    if (!im || im->width != images[0]->width || im->height != images[0]->height) {
      for (size_t k = 0; k < images.size(); ++k) {
        if (!images[k]) throw InputError("null image", {"", 0, "image"});
        out[k] = extractBatch({images[k]}, max_keypoints, {masks.empty() ? nullptr : masks[k]}).front();
      }
      return out;
    }
  for (size_t k = 0; k < masks.size(); ++k)
    if (masks[k] && (masks[k]->width != images[k]->width || masks[k]->height != images[k]->height ||
                     masks[k]->channels != 1 || masks[k]->pixels.size() != images[k]->pixels.size()))
      throw InputError("mask size differs from the image's", {"", 0, "mask"});

  c10::InferenceMode guard;
  InputGeometry geo;
  const torch::Tensor batch = preprocess(images, network_->preprocessing(), official_, device_, geo);
  const bool want_desc = options_.descriptors && network_->descriptorDim() > 0;
  const std::vector<Detections> det = network_->detect(batch, want_desc);
  const size_t cap = max_keypoints > 0 ? static_cast<size_t>(max_keypoints) : 0;
  for (size_t b = 0; b < images.size(); ++b) {
    const frontend::Mask* mask = masks.empty() ? nullptr : masks[b];
    const torch::Tensor kp = det[b].keypoints.to(torch::kCPU).to(torch::kFloat32).contiguous();
    const torch::Tensor sc = det[b].scores.to(torch::kCPU).to(torch::kFloat32).contiguous();
    const bool with_cov = det[b].covariances.defined();
    const torch::Tensor cov =
        with_cov ? det[b].covariances.to(torch::kCPU).to(torch::kFloat32).contiguous() : torch::Tensor();
    const float* kp_p = kp.data_ptr<float>();
    const float* sc_p = sc.data_ptr<float>();
    const int64_t n = kp.size(0);
    frontend::Keypoints& r = out[b];
    std::vector<int64_t> kept;
    for (int64_t i = 0; i < n && kept.size() < cap; ++i) {
      const Eigen::Vector2d p = geo.toImage(kp_p[2 * i], kp_p[2 * i + 1]);
      if (!geo.inImage(p)) continue;  // in the padding
      if (mask) {
        const int mx = std::clamp(static_cast<int>(std::lround(p.x())), 0, geo.width - 1);
        const int my = std::clamp(static_cast<int>(std::lround(p.y())), 0, geo.height - 1);
        if (mask->at(mx, my) != 255) continue;
      }
      kept.push_back(i);
      r.px.push_back(p);
      r.scores.push_back(std::clamp(sc_p[i], 0.0f, 1.0f));
      if (with_cov) {
        const float* c = cov.data_ptr<float>() + 4 * i;
        Eigen::Matrix2f m;
        m << c[0], c[1], c[2], c[3];
        // Covariances scale with the resize (official "ResizeToGrid").
        m(0, 0) *= static_cast<float>(geo.scale_x * geo.scale_x);
        m(1, 1) *= static_cast<float>(geo.scale_y * geo.scale_y);
        m(0, 1) *= static_cast<float>(geo.scale_x * geo.scale_y);
        m(1, 0) *= static_cast<float>(geo.scale_x * geo.scale_y);
        r.covariances.push_back(m);
      }
    }
    if (want_desc && !kept.empty()) {
      const torch::Tensor idx = torch::from_blob(kept.data(), {static_cast<int64_t>(kept.size())}, torch::kInt64)
                                    .to(det[b].keypoints.device());
      const torch::Tensor d = network_->describe(static_cast<int>(b), det[b].keypoints.index_select(0, idx))
                                  .to(torch::kCPU)
                                  .to(torch::kFloat32)
                                  .contiguous();
      const int64_t dim = d.size(1);
      r.descriptors.resize(static_cast<Eigen::Index>(kept.size()), static_cast<Eigen::Index>(dim));
      const float* dp = d.data_ptr<float>();
      for (size_t i = 0; i < kept.size(); ++i)
        for (int64_t j = 0; j < dim; ++j)
          r.descriptors(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) =
              dp[static_cast<int64_t>(i) * dim + j];
    } else if (want_desc) {
      r.descriptors.resize(0, network_->descriptorDim());
    }
  }
  return out;
}

}  // namespace dlvins::dnn
