#include "dlvins/sim/renderer.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "dlvins/core/error.h"
#include "dlvins/sim/box_world.h"

namespace dlvins::sim {
namespace {

/// Angle between two unit vectors, accurate for small angles.
double angleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return 2.0 * std::asin(std::min(1.0, 0.5 * (a - b).norm()));
}

/// Standard normal quantile by bisection on the CDF (only used to fill a table once).
double normalQuantile(double p) {
  double lo = -10.0, hi = 10.0;
  for (int i = 0; i < 100; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (0.5 * std::erfc(-mid / std::sqrt(2.0)) < p)
      lo = mid;
    else
      hi = mid;
  }
  return 0.5 * (lo + hi);
}

void checkOption(double value, double max, const char* field) {
  if (!std::isfinite(value) || value < 0.0 || value > max)
    throw InputError("photometric option out of range (finite, >= 0" + std::string(max < 1e300 ? ", <= 1" : "") + ")",
                     {"", 0, field});
}

}  // namespace

Renderer::Renderer(std::shared_ptr<const World> world, std::shared_ptr<const camera::CameraModel> camera)
    : world_(std::move(world)), camera_(std::move(camera)) {
  if (!world_ || !camera_) throw std::invalid_argument("Renderer: null world or camera");
  box_world_ = dynamic_cast<const BoxWorld*>(world_.get());
  const int width = camera_->width(), height = camera_->height();
  const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);

  // Row-major bearings first (double), then footprints from the neighbours, then tile order.
  std::vector<Eigen::Vector3d> rays(n, Eigen::Vector3d::Zero());
  std::vector<char> valid(n, 0);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const Eigen::Vector2d uv(x, y);
      Eigen::Vector3d bearing;
      Eigen::Vector2d back;
      if (!camera_->unproject(uv, bearing) || !bearing.allFinite() || !camera_->project(bearing, back) ||
          (back - uv).norm() > 0.01)
        continue;
      const std::size_t i = static_cast<std::size_t>(y) * width + x;
      rays[i] = bearing.normalized();
      valid[i] = 1;
    }
  }
  auto at = [&](int x, int y) { return static_cast<std::size_t>(y) * width + x; };
  auto neighbourAngle = [&](int x, int y, int dx, int dy) {
    const std::size_t i = at(x, y);
    const int xf = x + dx, yf = y + dy, xb = x - dx, yb = y - dy;
    if (xf < width && yf < height && valid[at(xf, yf)]) return angleBetween(rays[i], rays[at(xf, yf)]);
    if (xb >= 0 && yb >= 0 && valid[at(xb, yb)]) return angleBetween(rays[i], rays[at(xb, yb)]);
    return -1.0;
  };
  std::vector<float> footprint(n, -1.0f);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      if (!valid[at(x, y)]) continue;
      const double ax = neighbourAngle(x, y, 1, 0), ay = neighbourAngle(x, y, 0, 1);
      double spread = std::max(ax, ay);  // the larger extent: no aliasing along either axis
      if (spread <= 0.0) spread = 1e-3;
      footprint[at(x, y)] = static_cast<float>(spread);
    }
  }

  ray_x_.resize(n);
  ray_y_.resize(n);
  ray_z_.resize(n);
  footprint_.resize(n);
  std::size_t offset = 0;
  for (int y0 = 0; y0 < height; y0 += kTileSize) {
    for (int x0 = 0; x0 < width; x0 += kTileSize) {
      Tile tile;
      tile.x0 = x0;
      tile.y0 = y0;
      tile.width = std::min(kTileSize, width - x0);
      tile.height = std::min(kTileSize, height - y0);
      tile.offset = offset;
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (int y = y0; y < y0 + tile.height; ++y)
        for (int x = x0; x < x0 + tile.width; ++x)
          if (valid[at(x, y)]) sum += rays[at(x, y)];
      if (sum.norm() == 0.0) sum = Eigen::Vector3d::UnitZ();
      const Eigen::Vector3d axis = sum.normalized();
      double half = 0.0;
      for (int y = y0; y < y0 + tile.height; ++y) {
        for (int x = x0; x < x0 + tile.width; ++x) {
          const std::size_t i = at(x, y), k = offset++;
          const Eigen::Vector3d& ray = valid[i] ? rays[i] : axis;  // placeholder: any unit ray
          tile.all_valid = tile.all_valid && valid[i];
          half = std::max(half, angleBetween(axis, ray));
          ray_x_[k] = static_cast<float>(ray.x());
          ray_y_[k] = static_cast<float>(ray.y());
          ray_z_[k] = static_cast<float>(ray.z());
          footprint_[k] = footprint[i];
        }
      }
      half = std::min(half + 1e-3, 3.1);  // margin for float rounding of the rotated rays
      tile.axis_C = axis.cast<float>();
      tile.cos_half = static_cast<float>(std::cos(half));
      tile.sin_half = static_cast<float>(std::sin(half));
      tiles_.push_back(tile);
    }
  }

  // Unit-variance table of normal quantiles at the bin centres.
  const std::size_t bins = gauss_.size();
  double sum2 = 0.0;
  for (std::size_t i = 0; i < bins; ++i) {
    gauss_[i] = static_cast<float>(normalQuantile((static_cast<double>(i) + 0.5) / static_cast<double>(bins)));
    sum2 += static_cast<double>(gauss_[i]) * gauss_[i];
  }
  const float norm = static_cast<float>(1.0 / std::sqrt(sum2 / static_cast<double>(bins)));
  for (float& g : gauss_) g *= norm;
}

void Renderer::renderRadiance(std::span<const SE3> T_W_C, std::vector<float>& radiance,
                              std::vector<float>* range) const {
  if (T_W_C.empty()) throw std::invalid_argument("Renderer::renderRadiance: no pose");
  const int width = camera_->width();
  const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(camera_->height());
  radiance.resize(n);
  if (range) range->resize(n);
  if (!box_world_) {
    renderGeneric(T_W_C, radiance, range);
    return;
  }
  const std::size_t poses = T_W_C.size(), middle = poses / 2;
  std::vector<BoxWorld::Frame> frames(poses);
  for (std::size_t p = 0; p < poses; ++p) box_world_->prepare(T_W_C[p].rotation(), T_W_C[p].translation(), frames[p]);
  const float inv_poses = 1.0f / static_cast<float>(poses);

  alignas(64) float tile_range[kTileSize * kTileSize];
  alignas(64) float tile_middle[kTileSize * kTileSize];
  alignas(64) float tile_radiance[kTileSize * kTileSize];
  for (const Tile& tile : tiles_) {
    BoxWorld::Tile rays;
    rays.x = ray_x_.data() + tile.offset;
    rays.y = ray_y_.data() + tile.offset;
    rays.z = ray_z_.data() + tile.offset;
    rays.footprint = footprint_.data() + tile.offset;
    rays.count = tile.width * tile.height;
    rays.axis_C = tile.axis_C;
    rays.cos_half = tile.cos_half;
    rays.sin_half = tile.sin_half;
    for (std::size_t p = 0; p < poses; ++p)
      box_world_->castTile(frames[p], rays, p == middle ? tile_middle : tile_range, tile_radiance, p > 0);
    const float* fp = rays.footprint;
    for (int r = 0; r < tile.height; ++r) {
      const std::size_t row = static_cast<std::size_t>(tile.y0 + r) * width + tile.x0;
      const int k0 = r * tile.width;
      float* out = radiance.data() + row;
      for (int c = 0; c < tile.width; ++c) out[c] = tile_radiance[k0 + c] * inv_poses;
      if (range) std::copy_n(tile_middle + k0, tile.width, range->data() + row);
      if (!tile.all_valid) {
        for (int c = 0; c < tile.width; ++c) {
          if (fp[k0 + c] >= 0.0f) continue;
          out[c] = 0.0f;
          if (range) (*range)[row + c] = 0.0f;
        }
      }
    }
  }
}

void Renderer::renderGeneric(std::span<const SE3> T_W_C, std::vector<float>& radiance,
                             std::vector<float>* range) const {
  const int width = camera_->width();
  const std::size_t poses = T_W_C.size(), middle = poses / 2;
  std::fill(radiance.begin(), radiance.end(), 0.0f);
  if (range) std::fill(range->begin(), range->end(), 0.0f);
  for (std::size_t p = 0; p < poses; ++p) {
    const Eigen::Matrix3d R = T_W_C[p].rotation();
    const Eigen::Vector3d& origin = T_W_C[p].translation();
    for (const Tile& tile : tiles_) {
      for (int r = 0; r < tile.height; ++r) {
        for (int c = 0; c < tile.width; ++c) {
          const std::size_t k = tile.offset + static_cast<std::size_t>(r * tile.width + c);
          if (footprint_[k] < 0.0f) continue;
          const std::size_t i = static_cast<std::size_t>(tile.y0 + r) * width + tile.x0 + c;
          RayHit hit;
          const Eigen::Vector3d dir = R * Eigen::Vector3d(ray_x_[k], ray_y_[k], ray_z_[k]);
          if (!world_->cast(origin, dir, footprint_[k], hit)) continue;
          radiance[i] += hit.radiance / static_cast<float>(poses);
          if (range && p == middle) (*range)[i] = static_cast<float>(hit.range);
        }
      }
    }
  }
}

void Renderer::expose(const std::vector<float>& radiance, const PhotometricOptions& options, std::mt19937_64& rng,
                      Image8U& image) const {
  checkOption(options.noise_sigma, 1e308, "noise_sigma");
  checkOption(options.gain, 1e308, "gain");
  checkOption(options.vignetting, 1.0, "vignetting");
  const int width = camera_->width(), height = camera_->height();
  const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  if (radiance.size() != n) throw std::invalid_argument("Renderer::expose: radiance has the wrong size");
  image.width = width;
  image.height = height;
  image.channels = 1;
  image.pixels.resize(n);

  const float scale = static_cast<float>(255.0 * options.gain);
  const float sigma = static_cast<float>(options.noise_sigma);
  const float cx = 0.5f * static_cast<float>(width - 1), cy = 0.5f * static_cast<float>(height - 1);
  const float vig = static_cast<float>(options.vignetting) / std::max(1.0f, cx * cx + cy * cy);
  constexpr std::uint64_t kMask = (std::uint64_t{1} << kNoiseBits) - 1;
  constexpr int kPerWord = 64 / kNoiseBits;
  std::uint64_t word = 0;
  int left = 0;
  for (int y = 0; y < height; ++y) {
    const float dy2 = (static_cast<float>(y) - cy) * (static_cast<float>(y) - cy);
    const float* in = radiance.data() + static_cast<std::size_t>(y) * width;
    std::uint8_t* out = image.pixels.data() + static_cast<std::size_t>(y) * width;
    for (int x = 0; x < width; ++x) {
      const float dx = static_cast<float>(x) - cx;
      float value = in[x] * scale * (1.0f - vig * (dx * dx + dy2));
      if (sigma > 0.0f) {
        if (left == 0) {
          word = rng();
          left = kPerWord;
        }
        value += sigma * gauss_[static_cast<std::size_t>(word & kMask)];
        word >>= kNoiseBits;
        --left;
      }
      value = std::clamp(value, 0.0f, 255.0f);
      out[x] = static_cast<std::uint8_t>(value + 0.5f);
    }
  }
}

}  // namespace dlvins::sim
