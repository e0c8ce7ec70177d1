#include "dlvins/sim/box_world.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace dlvins::sim {
namespace {

/// 1 / d, with |d| kept away from 0 so that slab products stay finite (no 0 * inf).
inline float safeInverse(float d) {
  constexpr float kTiny = 1e-12f;
  if (d < kTiny && d > -kTiny) d = d < 0.0f ? -kTiny : kTiny;
  return 1.0f / d;
}

inline double safeInverse(double d) {
  constexpr double kTiny = 1e-30;
  if (d < kTiny && d > -kTiny) d = d < 0.0 ? -kTiny : kTiny;
  return 1.0 / d;
}

/// Wraps a texture coordinate into (-period, period): the pattern repeats with `period` texels
/// (every mip level has the same period in level-0 texels), and float keeps sub-texel precision.
inline float wrapTexels(double value, int period) {
  return static_cast<float>(std::fmod(value, static_cast<double>(period)));
}

}  // namespace

BoxWorld::BoxWorld(BoxWorldLayout layout, std::vector<Texture> textures)
    : layout_(std::move(layout)), textures_(std::move(textures)) {
  if (textures_.empty()) throw std::invalid_argument("BoxWorld: no textures");
  if (!((layout_.room_hi - layout_.room_lo).array() > 0.0).all())
    throw std::invalid_argument("BoxWorld: empty room");
  if (layout_.blocks.size() > static_cast<std::size_t>(kMaxBlocks))
    throw std::invalid_argument("BoxWorld: too many blocks");
  surfaces_.reserve(6 + 6 * layout_.blocks.size());
  addSurfaces(layout_.room_faces);
  for (const Block& block : layout_.blocks) {
    if (!((block.hi - block.lo).array() > 0.0).all()) throw std::invalid_argument("BoxWorld: empty block");
    addSurfaces(block.faces);
  }
}

void BoxWorld::addSurfaces(const std::array<SurfaceMap, 6>& faces) {
  for (int f = 0; f < 6; ++f) {
    const SurfaceMap& map = faces[static_cast<std::size_t>(f)];
    if (map.texture < 0 || static_cast<std::size_t>(map.texture) >= textures_.size())
      throw std::invalid_argument("BoxWorld: texture index out of range");
    if (!(map.texel_m > 0.0)) throw std::invalid_argument("BoxWorld: texel size must be positive");
    Surface s;
    s.texture = &textures_[static_cast<std::size_t>(map.texture)];
    s.inv_texel = static_cast<float>(1.0 / map.texel_m);
    s.normal = f / 2;
    if (s.normal == 2) {  // floor / ceiling
      s.axis_u = 0;
      s.axis_v = 1;
      s.sign_v = 1.0f;
    } else {  // walls: horizontal coordinate along u, down along v
      s.axis_u = s.normal == 0 ? 1 : 0;
      s.axis_v = 2;
      s.sign_v = -1.0f;
    }
    s.offset_u = map.offset_u;
    s.offset_v = map.offset_v;
    surfaces_.push_back(s);
  }
}

void BoxWorld::surfaceBase(int s, const Eigen::Vector3d& origin, float& base_u, float& base_v) const {
  const Surface& surface = surfaces_[static_cast<std::size_t>(s)];
  const double inv_texel = static_cast<double>(surface.inv_texel);
  base_u = wrapTexels((origin[surface.axis_u] + surface.offset_u) * inv_texel, surface.texture->width());
  base_v = wrapTexels((surface.sign_v * origin[surface.axis_v] + surface.offset_v) * inv_texel,
                      surface.texture->height());
}

void BoxWorld::prepare(const Eigen::Matrix3d& R_W_C, const Eigen::Vector3d& origin, Frame& frame) const {
  frame.R_W_C = R_W_C.cast<float>();
  for (int a = 0; a < 3; ++a) {
    frame.room_lo[static_cast<std::size_t>(a)] = static_cast<float>(layout_.room_lo[a] - origin[a]);
    frame.room_hi[static_cast<std::size_t>(a)] = static_cast<float>(layout_.room_hi[a] - origin[a]);
  }
  frame.blocks.resize(6 * layout_.blocks.size());
  for (std::size_t b = 0; b < layout_.blocks.size(); ++b) {
    for (int a = 0; a < 3; ++a) {
      frame.blocks[6 * b + static_cast<std::size_t>(a)] = static_cast<float>(layout_.blocks[b].lo[a] - origin[a]);
      frame.blocks[6 * b + 3 + static_cast<std::size_t>(a)] = static_cast<float>(layout_.blocks[b].hi[a] - origin[a]);
    }
  }
  frame.base_u.resize(surfaces_.size());
  frame.base_v.resize(surfaces_.size());
  for (std::size_t s = 0; s < surfaces_.size(); ++s)
    surfaceBase(static_cast<int>(s), origin, frame.base_u[s], frame.base_v[s]);
}

int BoxWorld::cull(const Frame& frame, const Eigen::Vector3f& axis_W, float cos_half, float sin_half, int* out) const {
  // A block may be hit only if its bounding sphere intersects the tile's cone of rays.
  int n = 0;
  const int blocks = static_cast<int>(layout_.blocks.size());
  for (int b = 0; b < blocks; ++b) {
    const float* bb = frame.blocks.data() + 6 * b;
    const Eigen::Vector3f lo(bb[0], bb[1], bb[2]);
    const Eigen::Vector3f hi(bb[3], bb[4], bb[5]);
    const Eigen::Vector3f centre = 0.5f * (lo + hi);
    const float radius = 0.5f * (hi - lo).norm() * 1.001f + 1e-4f;
    const float dist = centre.norm();
    bool candidate = dist <= radius;
    if (!candidate) {
      const float sin_b = radius / dist;
      const float cos_b = std::sqrt(std::max(0.0f, 1.0f - sin_b * sin_b));
      const float cos_limit = cos_half * cos_b - sin_half * sin_b;  // cos(half + beta)
      candidate = axis_W.dot(centre) >= cos_limit * dist;
    }
    if (candidate) out[n++] = b;
  }
  return n;
}

void BoxWorld::castTile(const Frame& frame, const Tile& tile, float* range, float* radiance, bool accumulate) const {
  alignas(64) float dx[kMaxBatch], dy[kMaxBatch], dz[kMaxBatch];
  alignas(64) float ix[kMaxBatch], iy[kMaxBatch], iz[kMaxBatch];
  alignas(64) float tt[kMaxBatch];
  alignas(64) int surf[kMaxBatch];
  int candidates[kMaxBlocks];
  const Eigen::Matrix3f& R = frame.R_W_C;
  const Eigen::Vector3f axis_W = R * tile.axis_C;
  const int n_candidates = cull(frame, axis_W, tile.cos_half, tile.sin_half, candidates);
  const float r00 = R(0, 0), r01 = R(0, 1), r02 = R(0, 2);
  const float r10 = R(1, 0), r11 = R(1, 1), r12 = R(1, 2);
  const float r20 = R(2, 0), r21 = R(2, 1), r22 = R(2, 2);
  const float rlx = frame.room_lo[0], rly = frame.room_lo[1], rlz = frame.room_lo[2];
  const float rhx = frame.room_hi[0], rhy = frame.room_hi[1], rhz = frame.room_hi[2];

  for (int start = 0; start < tile.count; start += kMaxBatch) {
    const int n = std::min(kMaxBatch, tile.count - start);
    const float* cx = tile.x + start;
    const float* cy = tile.y + start;
    const float* cz = tile.z + start;
    for (int i = 0; i < n; ++i) {
      dx[i] = r00 * cx[i] + r01 * cy[i] + r02 * cz[i];
      dy[i] = r10 * cx[i] + r11 * cy[i] + r12 * cz[i];
      dz[i] = r20 * cx[i] + r21 * cy[i] + r22 * cz[i];
    }
    for (int i = 0; i < n; ++i) {
      ix[i] = safeInverse(dx[i]);
      iy[i] = safeInverse(dy[i]);
      iz[i] = safeInverse(dz[i]);
    }
    // The room seen from inside: the exit point of the box. Face 2a + 1 is the +a side.
    for (int i = 0; i < n; ++i) {
      const bool px = ix[i] >= 0.0f, py = iy[i] >= 0.0f, pz = iz[i] >= 0.0f;
      const float tx = (px ? rhx : rlx) * ix[i];
      const float ty = (py ? rhy : rly) * iy[i];
      const float tz = (pz ? rhz : rlz) * iz[i];
      float t = tx;
      int s = px ? 1 : 0;
      const int sy = py ? 3 : 2;
      const int sz = pz ? 5 : 4;
      s = ty < t ? sy : s;
      t = ty < t ? ty : t;
      s = tz < t ? sz : s;
      t = tz < t ? tz : t;
      tt[i] = t;
      surf[i] = s;
    }
    // Solid blocks seen from outside: slab test, nearest entry in front of the origin wins.
    for (int c = 0; c < n_candidates; ++c) {
      const int b = candidates[c];
      const float* bb = frame.blocks.data() + 6 * b;
      const float lx = bb[0], ly = bb[1], lz = bb[2], hx = bb[3], hy = bb[4], hz = bb[5];
      const int base = 6 + 6 * b;
      for (int i = 0; i < n; ++i) {
        const float ax = lx * ix[i], bx = hx * ix[i];
        const float ay = ly * iy[i], by = hy * iy[i];
        const float az = lz * iz[i], bz = hz * iz[i];
        const bool lo_x = ax <= bx, lo_y = ay <= by, lo_z = az <= bz;
        const float nx = lo_x ? ax : bx, fx = lo_x ? bx : ax;
        const float ny = lo_y ? ay : by, fy = lo_y ? by : ay;
        const float nz = lo_z ? az : bz, fz = lo_z ? bz : az;
        float tn = nx;
        int f = lo_x ? 0 : 1;
        const int f_y = lo_y ? 2 : 3;
        const int f_z = lo_z ? 4 : 5;
        f = ny > tn ? f_y : f;
        tn = ny > tn ? ny : tn;
        f = nz > tn ? f_z : f;
        tn = nz > tn ? nz : tn;
        float tf = fx < fy ? fx : fy;
        tf = fz < tf ? fz : tf;
        const bool hit = (tn <= tf) & (tn > 0.0f) & (tn < tt[i]);
        tt[i] = hit ? tn : tt[i];
        surf[i] = hit ? base + f : surf[i];
      }
    }
    const float* fp = tile.footprint + start;
    float* out_range = range + start;
    float* out_radiance = radiance + start;
    for (int i = 0; i < n; ++i) {
      const int s = surf[i];
      const float d[3] = {dx[i], dy[i], dz[i]};
      const float value = shade(s, frame.base_u[static_cast<std::size_t>(s)], frame.base_v[static_cast<std::size_t>(s)],
                                tt[i], d, fp[i]);
      out_range[i] = tt[i];
      out_radiance[i] = accumulate ? out_radiance[i] + value : value;
    }
  }
}

bool BoxWorld::cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double footprint, RayHit& hit) const {
  if (!origin.allFinite() || !dir.allFinite() || dir.squaredNorm() == 0.0) return false;
  const Eigen::Vector3d inv(safeInverse(dir.x()), safeInverse(dir.y()), safeInverse(dir.z()));
  double t = std::numeric_limits<double>::infinity();
  int surface = -1;
  // Room from inside (only if the origin is inside it).
  if (((origin - layout_.room_lo).array() >= 0.0).all() && ((layout_.room_hi - origin).array() >= 0.0).all()) {
    for (int a = 0; a < 3; ++a) {
      const bool positive = inv[a] >= 0.0;
      const double ta = ((positive ? layout_.room_hi[a] : layout_.room_lo[a]) - origin[a]) * inv[a];
      if (ta < t) {
        t = ta;
        surface = 2 * a + (positive ? 1 : 0);
      }
    }
  }
  for (std::size_t b = 0; b < layout_.blocks.size(); ++b) {
    const Block& block = layout_.blocks[b];
    double tn = -std::numeric_limits<double>::infinity();
    double tf = std::numeric_limits<double>::infinity();
    int face = 0;
    for (int a = 0; a < 3; ++a) {
      const double t0 = (block.lo[a] - origin[a]) * inv[a];
      const double t1 = (block.hi[a] - origin[a]) * inv[a];
      const bool lo_first = t0 <= t1;
      const double near = lo_first ? t0 : t1;
      const double far = lo_first ? t1 : t0;
      if (near > tn) {
        tn = near;
        face = 2 * a + (lo_first ? 0 : 1);
      }
      tf = std::min(tf, far);
    }
    if (tn <= tf && tn > 0.0 && tn < t) {
      t = tn;
      surface = 6 + 6 * static_cast<int>(b) + face;
    }
  }
  if (surface < 0 || !std::isfinite(t)) return false;
  const Eigen::Vector3d unit = dir.normalized();
  const double range = t * dir.norm();
  float base_u = 0.0f, base_v = 0.0f;
  surfaceBase(surface, origin, base_u, base_v);
  const float d[3] = {static_cast<float>(unit.x()), static_cast<float>(unit.y()), static_cast<float>(unit.z())};
  hit.range = range;
  hit.radiance = shade(surface, base_u, base_v, static_cast<float>(range), d, static_cast<float>(footprint));
  return true;
}

}  // namespace dlvins::sim
