#pragma once
/// \file
/// The one place images become network input. Internal to dnn/ (includes torch).
///
/// - "letterbox" (the paper's): pad bottom / right with zeros to a multiple of the model's grid
///   (8 for SuperPoint / XFeat, 32 for ALIKED / RaCo); keypoints keep their coordinates, those in
///   the padding are dropped.
/// - "official" (each repository's own): `ResizeToGrid` (XFeat's preprocess_tensor: bilinear resize,
///   align_corners=false, to floor(H/32)*32 x floor(W/32)*32, keypoints scaled back by W/W', H/H'
///   exactly as the official code multiplies them), `ReplicatePadCentered` (ALIKED's InputPadder:
///   edge replication to a multiple of 32, split evenly with the extra pixel at the bottom / right,
///   keypoints shifted back), `PadBottomRight` (same as letterbox).
/// Grey 8-bit images become 1 channel (SuperPoint / XFeat: luminance = the grey value) or 3 equal
/// channels (ALIKED / RaCo), scaled to [0, 1].

#include <string>
#include <vector>

#include <torch/types.h>
#include <Eigen/Core>

#include "dlvins/core/image.h"

namespace dlvins::dnn {

enum class OfficialPreprocess { PadBottomRight, ResizeToGrid, ReplicatePadCentered };

struct PreprocessSpec {
  int channels = 1;  ///< 1 (luminance) or 3 (grey replicated)
  int grid = 8;      ///< letterbox padding multiple
  int official_grid = 32;
  OfficialPreprocess official = OfficialPreprocess::PadBottomRight;
};

/// How network-input pixels map to the original image: x_img = x_net * scale + offset.
struct InputGeometry {
  int width = 0, height = 0;          ///< original image
  int net_width = 0, net_height = 0;  ///< network input
  double scale_x = 1.0, scale_y = 1.0, offset_x = 0.0, offset_y = 0.0;
  Eigen::Vector2d toImage(double x, double y) const { return {x * scale_x + offset_x, y * scale_y + offset_y}; }
  /// Inside the original image: [-0.5, width - 0.5) x [-0.5, height - 0.5).
  bool inImage(const Eigen::Vector2d& p) const {
    return p.x() >= -0.5 && p.y() >= -0.5 && p.x() < width - 0.5 && p.y() < height - 0.5;
  }
};

/// "letterbox" or "official"; InputError (field "extractor.preprocess") otherwise.
bool isOfficialPreprocess(const std::string& mode);

/// Images of one size -> [B, C, H', W'] float32 in [0, 1] on `device`. InputError for an empty
/// image, a size mismatch in the batch, channels other than 1, or an image smaller than the grid.
torch::Tensor preprocess(const std::vector<const Image8U*>& images, const PreprocessSpec& spec, bool official,
                         const torch::Device& device, InputGeometry& geometry);

/// "cpu" or "cuda" (InputError naming field "extractor.device" when CUDA is unavailable or the
/// name is unknown).
torch::Device selectDevice(const std::string& name);
/// InputError naming `field` when `threads` is negative (0 = LibTorch's default).
void checkThreads(int threads, const std::string& field);

/// LibTorch's intra-op thread count is one process-wide value: this sets it to `threads` (when
/// > 0) for the scope and restores the previous count, so that an extractor and a matcher on the
/// same thread each run with their own setting.
class ScopedThreads {
 public:
  explicit ScopedThreads(int threads);
  ~ScopedThreads();
  ScopedThreads(const ScopedThreads&) = delete;
  ScopedThreads& operator=(const ScopedThreads&) = delete;

 private:
  int previous_ = 0;
};

}  // namespace dlvins::dnn
