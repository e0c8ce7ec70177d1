#pragma once
/// \file
/// The simulator's world: a room or hall built around the trajectory's bounding box, so the camera
/// always sees textured structure with depth variation (walls, floor, ceiling, boxes, pillars).

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace dlvins::sim {

struct WorldOptions {
  /// "room" (walls 1.5-3 m beyond the trajectory, boxes and pillars inside) or "hall" (larger and
  /// taller, more pillars, far walls for low parallax). InputError (field "--world") otherwise.
  std::string name = "room";
  /// Free space kept around every trajectory position: no surface closer than this [m].
  double clearance_m = 0.6;
  /// Folder of images (PNG/JPG) used as textures instead of procedural ones; empty = procedural.
  std::string textures_dir;
  std::uint64_t seed = 1;
};

/// Result of a ray cast.
struct RayHit {
  double range = 0.0;     ///< distance along the unit ray [m]
  float radiance = 0.0f;  ///< texture value at the hit, [0, 1], filtered for `footprint`
};

class World {
 public:
  /// Builds the world around the axis-aligned box of the trajectory's positions (world frame, z up:
  /// the floor is at the lowest z). No surface comes closer than options.clearance_m to any of the
  /// `positions` (all are checked; pass samples dense enough for the path between them). Textures
  /// are procedural, or photos: up to 8 of the *.png / *.jpg in options.textures_dir, chosen by
  /// the seed. Deterministic for a seed. InputError: unknown name (field "--world"), clearance not
  /// finite and >= 0 (field "clearance_m"), no or non-finite positions (field "positions"), textures
  /// folder missing, unreadable or without images (file = the folder, field "textures_dir"), an
  /// image that does not decode (file = the image). Takes ~0.15 s (textures).
  static std::shared_ptr<const World> build(const std::vector<Eigen::Vector3d>& positions, const WorldOptions& options);
  virtual ~World() = default;

  /// Casts the unit ray origin + s * dir. `footprint` is the ray's spread: the pixel's solid angle
  /// as an angle [rad] (texture filtering uses range * footprint / |cos(incidence)|, times a filter
  /// width of ~1.6 that stands for the optics' blur; 0 = point sampling). Returns false when nothing
  /// is hit (cannot happen from inside the room). Thread-safe.
  virtual bool cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double footprint, RayHit& hit) const = 0;

  /// Names the valid values of WorldOptions::name.
  static std::vector<std::string> names();
};

}  // namespace dlvins::sim
