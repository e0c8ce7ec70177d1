#include "dlvins/dnn/network_adapters.h"

#include <optional>

#include <fmt/format.h>

#include "dlvins/core/error.h"
#include "dlvins/dnn/aliked.h"
#include "dlvins/dnn/checkpoint.h"
#include "dlvins/dnn/raco.h"
#include "dlvins/dnn/superpoint.h"

namespace dlvins::dnn {
namespace {

namespace fs = std::filesystem;

class SuperPointNetwork final : public KeypointNetwork {
 public:
  explicit SuperPointNetwork(const fs::path& file) : file_(file), weights_(loadCheckpoint(file)) {
    net_.emplace(weights_, file_);  // checks every key now
  }
  std::string name() const override { return "superpoint"; }
  PreprocessSpec preprocessing() const override { return {1, 8, 8, OfficialPreprocess::PadBottomRight}; }
  int descriptorDim() const override { return static_cast<int>(SuperPoint::kDescriptorDim); }
  void to(const torch::Device& device) override {
    if (!device.is_cpu()) net_.emplace(weights_, file_, SuperPointOptions{}, device);
    weights_.clear();
  }
  std::vector<Detections> detect(const torch::Tensor& batch, bool with_descriptors) override {
    const SuperPointRaw raw = net_->forwardRaw(batch, with_descriptors);
    coarse_ = with_descriptors ? raw.descriptors.to(torch::kCPU) : torch::Tensor();
    const torch::Tensor heat = superPointHeatmap(raw.logits).to(torch::kCPU).contiguous();
    std::vector<Detections> out(static_cast<size_t>(batch.size(0)));
    for (int64_t b = 0; b < batch.size(0); ++b) {
      SuperPointFeatures f = selectSuperPointKeypoints(heat[b], net_->options(), 0, {}, &scratch_);
      out[static_cast<size_t>(b)] = {f.keypoints, f.scores, {}};
    }
    return out;
  }
  torch::Tensor describe(int b, const torch::Tensor& keypoints) override {
    return sampleSuperPointDescriptors(coarse_[b], keypoints.to(torch::kCPU));
  }

 private:
  fs::path file_;
  StateDict weights_;
  std::optional<SuperPoint> net_;
  torch::Tensor coarse_;
  std::vector<uint8_t> scratch_;
};

class AlikedNetwork final : public KeypointNetwork {
 public:
  AlikedNetwork(const std::string& model, const fs::path& file) : net_(model, loadCheckpoint(file), file) {}
  std::string name() const override { return net_.config().name; }
  PreprocessSpec preprocessing() const override {
    return {Aliked::kInputChannels, Aliked::kGridMultiple, Aliked::kGridMultiple,
            OfficialPreprocess::ReplicatePadCentered};
  }
  int descriptorDim() const override { return static_cast<int>(net_.descriptorDim()); }
  void to(const torch::Device& device) override { net_.to(device); }
  std::vector<Detections> detect(const torch::Tensor& batch, bool with_descriptors) override {
    dense_ = net_.encode(batch);
    if (!batch.device().is_cpu()) dense_ = Aliked::onCpu(dense_, with_descriptors);
    std::vector<Detections> out(static_cast<size_t>(batch.size(0)));
    for (int64_t b = 0; b < batch.size(0); ++b) {
      auto [kp, sc] = net_.detect(dense_, b, DkdOptions{}, ImageRegion{}, torch::Tensor());
      out[static_cast<size_t>(b)] = {kp, sc, {}};
    }
    if (!with_descriptors) dense_ = AlikedDense();
    return out;
  }
  torch::Tensor describe(int b, const torch::Tensor& keypoints) override {
    return net_.describe(dense_, b, keypoints, ImageRegion{});
  }

 private:
  Aliked net_;
  AlikedDense dense_;
};

class RacoNetwork final : public KeypointNetwork {
 public:
  RacoNetwork(const fs::path& file, const fs::path& describer_file) : net_(loadCheckpoint(file), file) {
    if (!describer_file.empty()) describer_.emplace("aliked-n16", loadCheckpoint(describer_file), describer_file);
  }
  std::string name() const override { return "raco"; }
  PreprocessSpec preprocessing() const override {
    return {Raco::kInputChannels, Raco::kGridMultiple, Raco::kGridMultiple, OfficialPreprocess::ReplicatePadCentered};
  }
  int descriptorDim() const override { return describer_ ? static_cast<int>(describer_->descriptorDim()) : 0; }
  void to(const torch::Device& device) override {
    net_.to(device);
    if (describer_) describer_->to(device);
  }
  std::vector<Detections> detect(const torch::Tensor& batch, bool with_descriptors) override {
    RacoRunOptions o;
    o.max_keypoints = kRacoCandidates;
    o.descriptors = false;  // described on demand at the kept keypoints
    const auto f = net_.forward(batch, o);
    dense_ = (with_descriptors && describer_) ? describer_->encode(batch) : AlikedDense();
    if (dense_.score.defined() && !batch.device().is_cpu()) dense_ = Aliked::onCpu(dense_, true);
    std::vector<Detections> out(f.size());
    for (size_t b = 0; b < f.size(); ++b) out[b] = {f[b].keypoints, f[b].scores, f[b].covariances};
    return out;
  }
  torch::Tensor describe(int b, const torch::Tensor& keypoints) override {
    return describer_->describe(dense_, b, keypoints, ImageRegion{});
  }

 private:
  Raco net_;
  std::optional<Aliked> describer_;
  AlikedDense dense_;
};

}  // namespace

std::unique_ptr<KeypointNetwork> makeSuperPointNetwork(const fs::path& file) {
  return std::make_unique<SuperPointNetwork>(file);
}
std::unique_ptr<KeypointNetwork> makeAlikedNetwork(const std::string& model, const fs::path& file) {
  return std::make_unique<AlikedNetwork>(model, file);
}
std::unique_ptr<KeypointNetwork> makeRacoNetwork(const fs::path& file, const fs::path& describer_file) {
  return std::make_unique<RacoNetwork>(file, describer_file);
}

}  // namespace dlvins::dnn
