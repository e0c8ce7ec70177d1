#pragma once
/// \file
/// Renders images through the real camera model: every pixel is unprojected (with distortion) to a
/// ray, once at construction, and intersected with the world for each pose.

#include <array>
#include <cstddef>
#include <memory>
#include <random>
#include <span>
#include <vector>

#include "dlvins/camera/camera_model.h"
#include "dlvins/core/image.h"
#include "dlvins/core/se3.h"
#include "dlvins/sim/world.h"

namespace dlvins::sim {

class BoxWorld;

struct PhotometricOptions {
  double noise_sigma = 1.5;  ///< white sensor noise, in grey levels (8-bit)
  double gain = 1.0;         ///< exposure x gain multiplier of the radiance [-]
  double vignetting = 0.15;  ///< brightness drop at the image corners [-]
};

/// Renders one camera. Thread-safe: the render calls are const and keep no state, so several
/// threads may share a Renderer (each with its own output buffers).
class Renderer {
 public:
  /// Unprojects every pixel once (pixels whose bearing does not project back within 0.01 px are
  /// left black) and measures each pixel's ray spread from its neighbours. std::invalid_argument on
  /// a null world or camera.
  Renderer(std::shared_ptr<const World> world, std::shared_ptr<const camera::CameraModel> camera);

  /// Radiance image (row-major, width*height, [0, 1]) at camera pose T_W_C, and optionally the
  /// range along each pixel's unit ray [m] (0 for pixels the model cannot unproject). With several
  /// poses (spread over the exposure time) the radiance is their average: motion blur; the range is
  /// then the one at the middle pose, T_W_C[size / 2]. The buffers are resized (reuse them: no
  /// allocation when they already have the size). std::invalid_argument when T_W_C is empty or a
  /// camera centre lies outside a room world. About 7 ms for 752 x 480 (one pose, one core).
  void renderRadiance(std::span<const SE3> T_W_C, std::vector<float>& radiance, std::vector<float>* range) const;

  /// Radiance -> 8-bit image: grey = 255 * gain * (1 - vignetting * r^2 / r_corner^2) * radiance
  /// + noise, rounded and clamped to [0, 255], where r is the distance to the image centre. The
  /// noise is zero-mean Gaussian with noise_sigma grey levels, drawn through a table of 2048
  /// quantiles (5 samples per rng() call; none when noise_sigma is 0). InputError on a negative
  /// or non-finite option (field "noise_sigma" / "gain" / "vignetting", vignetting in [0, 1]);
  /// std::invalid_argument when `radiance` does not have width*height values.
  void expose(const std::vector<float>& radiance, const PhotometricOptions& options, std::mt19937_64& rng,
              Image8U& image) const;

  const camera::CameraModel& camera() const { return *camera_; }

 private:
  /// A block of pixels whose rays are stored contiguously (structure of arrays, row-major inside
  /// the tile) with a cone that bounds them, for per-tile culling.
  struct Tile {
    int x0 = 0, y0 = 0, width = 0, height = 0;
    std::size_t offset = 0;  ///< first ray in the tile arrays
    Eigen::Vector3f axis_C = Eigen::Vector3f::UnitZ();
    float cos_half = -1.0f;
    float sin_half = 0.0f;
    bool all_valid = true;  ///< no pixel in the tile failed to unproject
  };
  static constexpr int kTileSize = 16;
  static constexpr int kNoiseBits = 11;

  void renderGeneric(std::span<const SE3> T_W_C, std::vector<float>& radiance, std::vector<float>* range) const;

  std::shared_ptr<const World> world_;
  std::shared_ptr<const camera::CameraModel> camera_;
  const BoxWorld* box_world_ = nullptr;  ///< the world, when it has the batch path
  std::vector<Tile> tiles_;
  /// Unit bearing per pixel in the camera frame, in tile order (a placeholder where unprojection
  /// fails) and the per-pixel ray spread [rad], negative where unprojection fails.
  std::vector<float> ray_x_, ray_y_, ray_z_, footprint_;
  std::array<float, std::size_t{1} << kNoiseBits> gauss_{};  ///< standard normal quantiles, unit variance
};

}  // namespace dlvins::sim
