#pragma once
/// \file
/// The concrete world behind World::build: the inside of an axis-aligned room plus axis-aligned
/// solid blocks (boxes, shelves, pillar segments), every face textured in metres. Besides the
/// generic World::cast it offers a batch path for the renderer: rays of one image tile sharing an
/// origin, intersected in float with structure-of-arrays loops and culled per tile.

#include <array>
#include <vector>

#include <Eigen/Core>

#include "dlvins/sim/texture.h"
#include "dlvins/sim/world.h"

namespace dlvins::sim {

/// How a texture is laid on one face. Walls map (horizontal coordinate, -z) to texture (u, v), so
/// photographs stand upright; floor and ceiling map (x, y).
struct SurfaceMap {
  int texture = 0;         ///< index into the world's textures
  double texel_m = 0.005;  ///< size of a level-0 texel on the surface [m]
  double offset_u = 0.0;   ///< shift of the pattern along u [m], so faces do not repeat each other
  double offset_v = 0.0;   ///< shift along v [m]
  /// Radiance factor in (0, 1]: a fixed, view-independent (Lambertian) shading per face, so faces
  /// of one block differ and depth edges show.
  double brightness = 1.0;
};

/// An axis-aligned solid block, seen from outside. Faces in the order -x, +x, -y, +y, -z, +z.
struct Block {
  Eigen::Vector3d lo = Eigen::Vector3d::Zero();  ///< min corner, world frame [m]
  Eigen::Vector3d hi = Eigen::Vector3d::Zero();  ///< max corner [m]
  std::array<SurfaceMap, 6> faces;
};

/// Geometry and texture mapping of a BoxWorld.
struct BoxWorldLayout {
  Eigen::Vector3d room_lo = Eigen::Vector3d::Zero();  ///< inner min corner of the room [m]
  Eigen::Vector3d room_hi = Eigen::Vector3d::Zero();  ///< inner max corner [m]
  std::array<SurfaceMap, 6> room_faces;               ///< -x, +x, -y, +y, -z (floor), +z (ceiling)
  std::vector<Block> blocks;                          ///< at most BoxWorld::kMaxBlocks
};

class BoxWorld final : public World {
 public:
  static constexpr int kMaxBlocks = 512;
  static constexpr int kMaxBatch = 256;  ///< rays per castTile chunk (stack scratch)
  /// Texture filter width in pixel footprints: mip level log2(kFilterWidth * range * footprint /
  /// |cos(incidence)| / texel). Above 1 it acts like the optics' blur (~1.6 px): without it the
  /// pattern is resolved right up to the pixel pitch and warping between views (stereo, nearby
  /// frames) differs by interpolation error at every edge.
  static constexpr float kFilterWidth = 1.6f;

  /// Rays of one image tile in the camera frame (unit, non-zero), with a cone bounding them.
  struct Tile {
    const float* x = nullptr;
    const float* y = nullptr;
    const float* z = nullptr;
    const float* footprint = nullptr;  ///< per-ray spread [rad]
    int count = 0;
    Eigen::Vector3f axis_C = Eigen::Vector3f::UnitZ();  ///< cone axis (unit, camera frame)
    float cos_half = -1.0f;                             ///< cos / sin of the cone half-angle
    float sin_half = 0.0f;
  };

  /// Everything that depends on the ray origin only, computed once per pose.
  struct Frame {
    Eigen::Matrix3f R_W_C = Eigen::Matrix3f::Identity();
    std::array<float, 3> room_lo{};  ///< room corners relative to the origin [m]
    std::array<float, 3> room_hi{};
    std::vector<float> blocks;  ///< per block: lo xyz, hi xyz relative to the origin [m]
    /// per block, for culling: bounding-sphere centre xyz relative to the origin [m], its distance,
    /// cos and sin of the half-angle it subtends (cos = -2 when the origin is inside the sphere)
    std::vector<float> spheres;
    std::vector<float> base_u;  ///< per surface: texture coordinate of the origin [texels], wrapped
    std::vector<float> base_v;
  };

  /// `layout` must have a non-empty room, blocks with lo < hi and texture indices < textures.size()
  /// (std::invalid_argument otherwise).
  BoxWorld(BoxWorldLayout layout, std::vector<Texture> textures);

  bool cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double footprint, RayHit& hit) const override;

  /// Per-pose precomputation for castTile (the camera centre is the rays' origin, which must be
  /// inside the room: std::invalid_argument otherwise).
  void prepare(const Eigen::Matrix3d& R_W_C, const Eigen::Vector3d& origin, Frame& frame) const;

  /// Casts the rays of `tile` rotated by frame.R_W_C; writes range [m] and filtered radiance per
  /// ray (`radiance` is added to instead of overwritten when `accumulate`).
  void castTile(const Frame& frame, const Tile& tile, float* range, float* radiance, bool accumulate) const;

  const BoxWorldLayout& layout() const { return layout_; }
  const std::vector<Texture>& textures() const { return textures_; }

 private:
  /// Flattened texture mapping: surfaces 0-5 are the room's faces, 6 + 6 b + f block b's face f.
  struct Surface {
    int texture = 0;
    int normal = 0;                                      ///< axis of the face normal
    Eigen::Vector3f normal_W = Eigen::Vector3f::Zero();  ///< unit normal (sign irrelevant)
    Eigen::Vector3f du_W = Eigen::Vector3f::Zero();      ///< texture u per metre along each axis [texel/m]
    Eigen::Vector3f dv_W = Eigen::Vector3f::Zero();      ///< texture v per metre [texel/m]
    float inv_texel = 200.0f;                            ///< texels per metre
    int axis_u = 0, axis_v = 0;                          ///< world axes along u and v
    double sign_v = 1.0;                                 ///< v = sign_v * coordinate (walls: -z)
    double offset_u = 0.0, offset_v = 0.0;               ///< [m]
    float brightness = 1.0f;
  };

  /// Texture coordinates [texels] and footprint [texels] of surface `s` hit at range t along the
  /// unit direction (dx, dy, dz); base_u / base_v are the surface's coordinates of the origin.
  void textureCoordinates(int s, float base_u, float base_v, float t, float dx, float dy, float dz, float footprint,
                          float& u, float& v, float& texels) const {
    const Surface& surface = surfaces_[static_cast<std::size_t>(s)];
    float cos_incidence = surface.normal_W.x() * dx + surface.normal_W.y() * dy + surface.normal_W.z() * dz;
    cos_incidence = cos_incidence < 0.0f ? -cos_incidence : cos_incidence;
    cos_incidence = cos_incidence < 0.02f ? 0.02f : cos_incidence;
    u = base_u + t * (surface.du_W.x() * dx + surface.du_W.y() * dy + surface.du_W.z() * dz);
    v = base_v + t * (surface.dv_W.x() * dx + surface.dv_W.y() * dy + surface.dv_W.z() * dz);
    texels = kFilterWidth * t * footprint * surface.inv_texel / cos_incidence;
  }

  void addSurfaces(const std::array<SurfaceMap, 6>& faces);
  void surfaceBase(int s, const Eigen::Vector3d& origin, float& base_u, float& base_v) const;
  int cull(const Frame& frame, const Eigen::Vector3f& axis_W, float cos_half, float sin_half, int* out) const;

  BoxWorldLayout layout_;
  std::vector<Texture> textures_;
  std::vector<Surface> surfaces_;
};

}  // namespace dlvins::sim
