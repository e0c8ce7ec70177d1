#include "dlvins/sim/world.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <random>
#include <string>
#include <unordered_map>

#include "dlvins/core/error.h"
#include "dlvins/io/image_io.h"
#include "dlvins/sim/box_world.h"
#include "dlvins/sim/texture.h"

namespace dlvins::sim {
namespace {

namespace fs = std::filesystem;

/// Light from above and one side: a fixed shading per face direction (-x, +x, -y, +y, -z, +z),
/// varied per face by the seed.
constexpr std::array<double, 6> kFaceLight{0.92, 0.78, 0.85, 0.97, 0.62, 0.9};

/// Uniform numbers from raw 64-bit words: the same sequence with every standard library.
class Uniform {
 public:
  explicit Uniform(std::uint64_t seed) : engine_(seed) {}
  double operator()() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double operator()(double lo, double hi) { return lo + (hi - lo) * (*this)(); }
  int index(int n) { return std::min(n - 1, static_cast<int>((*this)() * n)); }
  std::uint64_t bits() { return engine_(); }

 private:
  std::mt19937_64 engine_;
};

/// Sizes and counts of one world kind. Distances are beyond the trajectory's box + clearance [m].
struct WorldKind {
  double wall_min, wall_max;        ///< wall distance
  double floor_min, floor_max;      ///< floor distance below the box
  double ceiling_min, ceiling_max;  ///< ceiling distance above the box
  double floor_area_per_box;        ///< [m^2] of floor per floor box
  int boxes_min, boxes_max;
  double box_size_min, box_size_max;
  double floor_area_per_pillar;
  int pillars_min, pillars_max;
  double pillar_min, pillar_max;          ///< pillar side [m]
  double room_texel_min, room_texel_max;  ///< texel size on the room's faces [m]
};

// Room: walls 1.5-3 m beyond (sized from the box), a few pillars. Hall: far walls, tall, many pillars.
constexpr WorldKind kRoom{1.5, 3.0, 1.5, 3.0, 1.5, 3.0, 5.0, 6, 40, 0.3, 1.2, 40.0, 2, 5, 0.3, 0.6, 0.006, 0.008};
constexpr WorldKind kHall{5.0, 9.0, 1.5, 3.0, 5.0, 8.0, 12.0, 10, 60, 0.5, 2.0, 20.0, 8, 30, 0.4, 0.8, 0.008, 0.010};

constexpr int kRoomTextureLog2 = 11;    // 2048 texels: 12-20 m before a room face repeats
constexpr int kObjectTextureLog2 = 10;  // 1024 texels for boxes and pillars
constexpr int kRoomTextures = 3;
constexpr int kObjectTextures = 4;
constexpr int kMaxPhotos = 8;

/// Trajectory positions bucketed in a coarse grid, to test boxes against all of them quickly.
struct PositionGrid {
  double cell = 1.0;
  std::unordered_map<std::int64_t, std::vector<Eigen::Vector3d>> cells;

  static std::int64_t key(std::int64_t ix, std::int64_t iy, std::int64_t iz) {
    constexpr std::int64_t kOffset = 1 << 20;
    return ((ix + kOffset) << 42) | ((iy + kOffset) << 21) | (iz + kOffset);
  }
  std::int64_t index(double v) const { return static_cast<std::int64_t>(std::floor(v / cell)); }
};

PositionGrid makeGrid(const std::vector<Eigen::Vector3d>& positions, double cell) {
  PositionGrid grid;
  grid.cell = cell;
  for (const Eigen::Vector3d& p : positions)
    grid.cells[PositionGrid::key(grid.index(p.x()), grid.index(p.y()), grid.index(p.z()))].push_back(p);
  return grid;
}

/// Whether some position is closer than `clearance` to the box [lo, hi].
bool intrudes(const PositionGrid& grid, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double clearance) {
  const double c2 = clearance * clearance;
  for (std::int64_t ix = grid.index(lo.x() - clearance); ix <= grid.index(hi.x() + clearance); ++ix)
    for (std::int64_t iy = grid.index(lo.y() - clearance); iy <= grid.index(hi.y() + clearance); ++iy)
      for (std::int64_t iz = grid.index(lo.z() - clearance); iz <= grid.index(hi.z() + clearance); ++iz) {
        const auto it = grid.cells.find(PositionGrid::key(ix, iy, iz));
        if (it == grid.cells.end()) continue;
        for (const Eigen::Vector3d& p : it->second) {
          const Eigen::Vector3d gap = (lo - p).cwiseMax(p - hi).cwiseMax(0.0);
          if (gap.squaredNorm() < c2) return true;
        }
      }
  return false;
}

class LayoutBuilder {
 public:
  LayoutBuilder(const std::vector<Eigen::Vector3d>& positions, const WorldOptions& options, const WorldKind& kind,
                int room_textures, int object_textures, bool photos)
      : rng_(options.seed ^ 0x5DEECE66Dull),
        clearance_(options.clearance_m),
        grid_(makeGrid(positions, std::max(0.25, options.clearance_m))),
        kind_(kind),
        room_textures_(room_textures),
        object_textures_(object_textures),
        photos_(photos) {
    Eigen::Vector3d lo = positions.front(), hi = positions.front();
    for (const Eigen::Vector3d& p : positions) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    const Eigen::Vector3d extent = hi - lo;
    // Walls further away for bigger trajectories, within the kind's range.
    const double size = std::max(extent.x(), extent.y());
    const double base = std::clamp(kind.wall_min + 0.15 * size, kind.wall_min, kind.wall_max);
    for (int a = 0; a < 2; ++a) {
      layout_.room_lo[a] = lo[a] - clearance_ - std::clamp(base * rng_(0.85, 1.15), kind.wall_min, kind.wall_max);
      layout_.room_hi[a] = hi[a] + clearance_ + std::clamp(base * rng_(0.85, 1.15), kind.wall_min, kind.wall_max);
    }
    layout_.room_lo.z() = lo.z() - clearance_ - rng_(kind.floor_min, kind.floor_max);
    layout_.room_hi.z() = hi.z() + clearance_ + rng_(kind.ceiling_min, kind.ceiling_max);
    for (int f = 0; f < 6; ++f) {
      SurfaceMap& map = layout_.room_faces[static_cast<std::size_t>(f)];
      // Procedural: faces take the big textures in turn (opposite walls differ); photos: any.
      map.texture = photos_ ? rng_.index(room_textures_) : ((f + 1) / 2) % room_textures_;
      map.texel_m = rng_(kind.room_texel_min, kind.room_texel_max);
      map.offset_u = rng_(0.0, 50.0);
      map.offset_v = rng_(0.0, 50.0);
      // Seen from inside, the -x wall faces +x: the room's faces take the opposite direction's light.
      map.brightness = std::min(1.0, kFaceLight[static_cast<std::size_t>(f ^ 1)] * rng_(0.92, 1.08));
    }
  }

  BoxWorldLayout build() {
    const Eigen::Vector3d room = layout_.room_hi - layout_.room_lo;
    const double floor_area = room.x() * room.y();
    const int boxes =
        std::clamp(static_cast<int>(floor_area / kind_.floor_area_per_box), kind_.boxes_min, kind_.boxes_max);
    const int pillars =
        std::clamp(static_cast<int>(floor_area / kind_.floor_area_per_pillar), kind_.pillars_min, kind_.pillars_max);
    const int shelves = std::clamp(static_cast<int>(2.0 * (room.x() + room.y()) / 3.0), 4, 20);
    const int hanging = std::clamp(static_cast<int>(floor_area / 15.0), 3, 10);
    for (int k = 0; k < pillars; ++k) place([&] { return pillar(); }, true);
    for (int k = 0; k < boxes; ++k) place([&] { return floorBox(); }, false);
    for (int k = 0; k < shelves; ++k) place([&] { return shelf(); }, false);
    for (int k = 0; k < hanging; ++k) place([&] { return hangingBox(); }, false);
    return layout_;
  }

 private:
  /// Tries a few random placements; keeps the first that leaves every position its clearance.
  template <typename Make>
  void place(Make make, bool split) {
    for (int attempt = 0; attempt < 40; ++attempt) {
      Block block = make();
      if (intrudes(grid_, block.lo, block.hi, clearance_)) continue;
      for (std::size_t f = 0; f < 6; ++f) {
        SurfaceMap& map = block.faces[f];
        map.texture = photos_ ? rng_.index(room_textures_) : room_textures_ + rng_.index(object_textures_);
        map.texel_m = rng_(0.005, 0.007);
        map.offset_u = rng_(0.0, 50.0);
        map.offset_v = rng_(0.0, 50.0);
        map.brightness = std::min(1.0, kFaceLight[f] * rng_(0.92, 1.08));
      }
      // Tall blocks are stored as stacked segments with the same mapping: tighter culling cones.
      const double height = block.hi.z() - block.lo.z();
      const int segments = split ? std::clamp(static_cast<int>(std::ceil(height / 2.0)), 1, 4) : 1;
      for (int s = 0; s < segments; ++s) {
        Block segment = block;
        segment.lo.z() = block.lo.z() + height * s / segments;
        segment.hi.z() = s + 1 == segments ? block.hi.z() : block.lo.z() + height * (s + 1) / segments;
        if (static_cast<int>(layout_.blocks.size()) < BoxWorld::kMaxBlocks) layout_.blocks.push_back(segment);
      }
      return;
    }
  }

  Eigen::Vector3d randomFloorPoint(double sx, double sy) {
    return {rng_(layout_.room_lo.x(), layout_.room_hi.x() - sx), rng_(layout_.room_lo.y(), layout_.room_hi.y() - sy),
            layout_.room_lo.z()};
  }

  Block pillar() {
    const double side = rng_(kind_.pillar_min, kind_.pillar_max);
    const double other = side * rng_(0.8, 1.25);
    Block b;
    b.lo = randomFloorPoint(side, other);
    b.hi = b.lo + Eigen::Vector3d(side, other, layout_.room_hi.z() - layout_.room_lo.z());
    return b;
  }

  Block floorBox() {
    const double sx = rng_(kind_.box_size_min, kind_.box_size_max);
    const double sy = rng_(kind_.box_size_min, kind_.box_size_max);
    const double room_height = layout_.room_hi.z() - layout_.room_lo.z();
    const double sz = std::min(rng_(0.3, 2.2), 0.8 * room_height);
    Block b;
    b.lo = randomFloorPoint(sx, sy);
    b.hi = b.lo + Eigen::Vector3d(sx, sy, sz);
    return b;
  }

  /// A block on a wall (shelf, cabinet, beam): parallax against the wall right behind it.
  Block shelf() {
    const int wall = rng_.index(4);
    const int along = wall < 2 ? 1 : 0;  // walls -x/+x run along y
    const int across = 1 - along;
    const double width = rng_(0.5, 2.0);
    const double depth = rng_(0.15, 0.5);
    const double height = rng_(0.15, 0.8);
    const double floor = layout_.room_lo.z(), ceiling = layout_.room_hi.z();
    Block b;
    b.lo[along] = rng_(layout_.room_lo[along], layout_.room_hi[along] - width);
    b.hi[along] = b.lo[along] + width;
    if (wall % 2 == 0) {
      b.lo[across] = layout_.room_lo[across];
      b.hi[across] = b.lo[across] + depth;
    } else {
      b.hi[across] = layout_.room_hi[across];
      b.lo[across] = b.hi[across] - depth;
    }
    b.lo.z() = rng_(floor + 0.3, std::max(floor + 0.3, ceiling - 0.3 - height));
    b.hi.z() = b.lo.z() + height;
    return b;
  }

  Block hangingBox() {
    const double sx = rng_(0.3, 1.2), sy = rng_(0.3, 1.2), sz = rng_(0.2, 0.8);
    Block b;
    b.lo = randomFloorPoint(sx, sy);
    b.lo.z() = layout_.room_hi.z() - sz;
    b.hi = b.lo + Eigen::Vector3d(sx, sy, sz);
    return b;
  }

  Uniform rng_;
  double clearance_;
  PositionGrid grid_;
  WorldKind kind_;
  int room_textures_;
  int object_textures_;
  bool photos_;
  BoxWorldLayout layout_;
};

bool isImageFile(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg";
}

/// Up to kMaxPhotos images of the folder (a seeded choice among all of them, sorted by name first).
std::vector<Texture> loadPhotos(const std::string& dir, std::uint64_t seed) {
  const InputLocation where{dir, 0, "textures_dir"};
  std::vector<fs::path> files;
  try {
    if (!fs::is_directory(dir)) throw InputError("textures folder not found (or not a folder)", where);
    for (const fs::directory_entry& entry : fs::directory_iterator(dir))
      if (entry.is_regular_file() && isImageFile(entry.path())) files.push_back(entry.path());
  } catch (const fs::filesystem_error& e) {
    throw InputError(std::string("cannot read the textures folder: ") + e.what(), where);
  }
  if (files.empty()) throw InputError("no *.png / *.jpg images in the textures folder", where);
  std::sort(files.begin(), files.end());
  Uniform rng(seed ^ 0xC0FFEEull);
  for (std::size_t i = 0; i + 1 < files.size(); ++i)  // partial Fisher-Yates: the first picks
    std::swap(files[i], files[i + static_cast<std::size_t>(rng.index(static_cast<int>(files.size() - i)))]);
  files.resize(std::min<std::size_t>(files.size(), kMaxPhotos));
  std::vector<Texture> textures;
  for (const fs::path& file : files) textures.push_back(Texture::fromImage(io::readGrayImage(file), 1024, 512));
  return textures;
}

}  // namespace

std::vector<std::string> World::names() { return {"room", "hall"}; }

std::shared_ptr<const World> World::build(const std::vector<Eigen::Vector3d>& positions, const WorldOptions& options) {
  const WorldKind* kind = nullptr;
  if (options.name == "room") kind = &kRoom;
  if (options.name == "hall") kind = &kHall;
  if (!kind) throw InputError("unknown world '" + options.name + "' (valid: room, hall)", {"", 0, "--world"});
  if (!std::isfinite(options.clearance_m) || options.clearance_m < 0.0)
    throw InputError("clearance must be a finite, non-negative distance [m]", {"", 0, "clearance_m"});
  if (positions.empty()) throw InputError("no trajectory positions to build the world around", {"", 0, "positions"});
  for (const Eigen::Vector3d& p : positions)
    if (!p.allFinite()) throw InputError("non-finite trajectory position", {"", 0, "positions"});

  std::vector<Texture> textures;
  int room_textures = 0, object_textures = 0;
  const bool photos = !options.textures_dir.empty();
  if (photos) {
    textures = loadPhotos(options.textures_dir, options.seed);
    room_textures = static_cast<int>(textures.size());
  } else {
    std::vector<float> scratch;  // one work buffer for all textures
    Uniform rng(options.seed ^ 0x7E47u);
    for (int k = 0; k < kRoomTextures; ++k)
      textures.push_back(Texture::procedural(rng.bits(), kRoomTextureLog2, &scratch));
    for (int k = 0; k < kObjectTextures; ++k)
      textures.push_back(Texture::procedural(rng.bits(), kObjectTextureLog2, &scratch));
    room_textures = kRoomTextures;
    object_textures = kObjectTextures;
  }
  LayoutBuilder builder(positions, options, *kind, room_textures, object_textures, photos);
  return std::make_shared<BoxWorld>(builder.build(), std::move(textures));
}

}  // namespace dlvins::sim
