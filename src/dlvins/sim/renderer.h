#pragma once
/// \file
/// Renders images through the real camera model: every pixel is unprojected (with distortion) to a
/// ray, once at construction, and intersected with the world for each pose.

#include <memory>
#include <random>
#include <span>
#include <vector>

#include "dlvins/camera/camera_model.h"
#include "dlvins/core/image.h"
#include "dlvins/core/se3.h"
#include "dlvins/sim/world.h"

namespace dlvins::sim {

struct PhotometricOptions {
  double noise_sigma = 1.5;        ///< white sensor noise, in grey levels (8-bit)
  double gain = 1.0;               ///< exposure x gain multiplier of the radiance [-]
  double vignetting = 0.15;        ///< brightness drop at the image corners [-]
};

class Renderer {
 public:
  Renderer(std::shared_ptr<const World> world, std::shared_ptr<const camera::CameraModel> camera);

  /// Radiance image (row-major, width*height, [0, 1]) at camera pose T_W_C, and optionally the
  /// range along each pixel's unit ray [m] (0 for pixels the model cannot unproject). With several
  /// poses (spread over the exposure time) the radiance is their average: motion blur.
  void renderRadiance(std::span<const SE3> T_W_C, std::vector<float>& radiance, std::vector<float>* range) const;

  /// Radiance -> 8-bit image: gain, vignetting, noise (from `rng`), rounding and clamping.
  void expose(const std::vector<float>& radiance, const PhotometricOptions& options, std::mt19937_64& rng,
              Image8U& image) const;

  const camera::CameraModel& camera() const { return *camera_; }

 private:
  std::shared_ptr<const World> world_;
  std::shared_ptr<const camera::CameraModel> camera_;
  std::vector<Eigen::Vector3f> rays_C_;  ///< unit bearing per pixel (zero where unprojection fails)
  std::vector<float> footprint_;         ///< per-pixel ray spread [rad]
};

}  // namespace dlvins::sim
