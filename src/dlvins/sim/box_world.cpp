#include "dlvins/sim/box_world.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace dlvins::sim {
namespace {

/// 1 / d, with |d| kept away from 0 so that slab products stay finite (no 0 * inf).
inline float safeInverse(float d) {  // branch-free: the loops over it vectorize
  return 1.0f / std::copysign(std::max(std::fabs(d), 1e-12f), d);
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

#if defined(__SSE2__)
inline __m128 select(__m128 mask, __m128 a, __m128 b) { return _mm_or_ps(_mm_and_ps(mask, a), _mm_andnot_ps(mask, b)); }
inline __m128i select(__m128 mask, __m128i a, __m128i b) {
  const __m128i m = _mm_castps_si128(mask);
  return _mm_or_si128(_mm_and_si128(m, a), _mm_andnot_si128(m, b));
}
#endif

/// The room seen from inside: range to the box's exit point and the face hit (2 a + 1 is the +a
/// side) for n rays (n a multiple of 4) given by their inverse directions.
void roomExit(int n, const float* ix, const float* iy, const float* iz, const float* lo, const float* hi, float* tt,
              int* surf) {
#if defined(__SSE2__)
  const __m128 zero = _mm_setzero_ps();
  const __m128 lx = _mm_set1_ps(lo[0]), ly = _mm_set1_ps(lo[1]), lz = _mm_set1_ps(lo[2]);
  const __m128 hx = _mm_set1_ps(hi[0]), hy = _mm_set1_ps(hi[1]), hz = _mm_set1_ps(hi[2]);
  const __m128i s0 = _mm_set1_epi32(0), s1 = _mm_set1_epi32(1), s2 = _mm_set1_epi32(2);
  const __m128i s3 = _mm_set1_epi32(3), s4 = _mm_set1_epi32(4), s5 = _mm_set1_epi32(5);
  for (int i = 0; i < n; i += 4) {
    const __m128 vx = _mm_load_ps(ix + i), vy = _mm_load_ps(iy + i), vz = _mm_load_ps(iz + i);
    const __m128 px = _mm_cmpge_ps(vx, zero), py = _mm_cmpge_ps(vy, zero), pz = _mm_cmpge_ps(vz, zero);
    const __m128 tx = _mm_mul_ps(select(px, hx, lx), vx);
    const __m128 ty = _mm_mul_ps(select(py, hy, ly), vy);
    const __m128 tz = _mm_mul_ps(select(pz, hz, lz), vz);
    __m128 t = tx;
    __m128i s = select(px, s1, s0);
    const __m128 my = _mm_cmplt_ps(ty, t);
    s = select(my, select(py, s3, s2), s);
    t = select(my, ty, t);
    const __m128 mz = _mm_cmplt_ps(tz, t);
    s = select(mz, select(pz, s5, s4), s);
    t = select(mz, tz, t);
    _mm_store_ps(tt + i, t);
    _mm_store_si128(reinterpret_cast<__m128i*>(surf + i), s);
  }
#else
  for (int i = 0; i < n; ++i) {
    const bool px = ix[i] >= 0.0f, py = iy[i] >= 0.0f, pz = iz[i] >= 0.0f;
    const float tx = (px ? hi[0] : lo[0]) * ix[i];
    const float ty = (py ? hi[1] : lo[1]) * iy[i];
    const float tz = (pz ? hi[2] : lo[2]) * iz[i];
    float t = tx;
    int s = px ? 1 : 0;
    if (ty < t) {
      t = ty;
      s = py ? 3 : 2;
    }
    if (tz < t) {
      t = tz;
      s = pz ? 5 : 4;
    }
    tt[i] = t;
    surf[i] = s;
  }
#endif
}

/// A solid block seen from outside (slab test): where a ray enters it in front of the origin and
/// closer than tt, updates tt and surf (base + face, faces -x, +x, -y, +y, -z, +z). n % 4 == 0;
/// bb = lo xyz, hi xyz relative to the origin.
void blockEntry(int n, const float* ix, const float* iy, const float* iz, const float* bb, int base, float* tt,
                int* surf) {
#if defined(__SSE2__)
  const __m128 zero = _mm_setzero_ps();
  const __m128 lx = _mm_set1_ps(bb[0]), ly = _mm_set1_ps(bb[1]), lz = _mm_set1_ps(bb[2]);
  const __m128 hx = _mm_set1_ps(bb[3]), hy = _mm_set1_ps(bb[4]), hz = _mm_set1_ps(bb[5]);
  const __m128i f0 = _mm_set1_epi32(base), f1 = _mm_set1_epi32(base + 1), f2 = _mm_set1_epi32(base + 2);
  const __m128i f3 = _mm_set1_epi32(base + 3), f4 = _mm_set1_epi32(base + 4), f5 = _mm_set1_epi32(base + 5);
  for (int i = 0; i < n; i += 4) {
    const __m128 vx = _mm_load_ps(ix + i), vy = _mm_load_ps(iy + i), vz = _mm_load_ps(iz + i);
    const __m128 ax = _mm_mul_ps(lx, vx), bx = _mm_mul_ps(hx, vx);
    const __m128 ay = _mm_mul_ps(ly, vy), by = _mm_mul_ps(hy, vy);
    const __m128 az = _mm_mul_ps(lz, vz), bz = _mm_mul_ps(hz, vz);
    const __m128 lo_x = _mm_cmple_ps(ax, bx), lo_y = _mm_cmple_ps(ay, by), lo_z = _mm_cmple_ps(az, bz);
    const __m128 nx = select(lo_x, ax, bx), fx = select(lo_x, bx, ax);
    const __m128 ny = select(lo_y, ay, by), fy = select(lo_y, by, ay);
    const __m128 nz = select(lo_z, az, bz), fz = select(lo_z, bz, az);
    __m128 tn = nx;
    __m128i f = select(lo_x, f0, f1);
    const __m128 my = _mm_cmpgt_ps(ny, tn);
    f = select(my, select(lo_y, f2, f3), f);
    tn = select(my, ny, tn);
    const __m128 mz = _mm_cmpgt_ps(nz, tn);
    f = select(mz, select(lo_z, f4, f5), f);
    tn = select(mz, nz, tn);
    const __m128 tf = _mm_min_ps(fz, _mm_min_ps(fx, fy));
    const __m128 t_old = _mm_load_ps(tt + i);
    const __m128 hit = _mm_and_ps(_mm_and_ps(_mm_cmple_ps(tn, tf), _mm_cmpgt_ps(tn, zero)), _mm_cmplt_ps(tn, t_old));
    _mm_store_ps(tt + i, select(hit, tn, t_old));
    __m128i* s = reinterpret_cast<__m128i*>(surf + i);
    _mm_store_si128(s, select(hit, f, _mm_load_si128(s)));
  }
#else
  for (int i = 0; i < n; ++i) {
    const float a[3] = {bb[0] * ix[i], bb[1] * iy[i], bb[2] * iz[i]};
    const float b[3] = {bb[3] * ix[i], bb[4] * iy[i], bb[5] * iz[i]};
    float tn = -1.0f, tf = 0.0f;
    int f = 0;
    for (int k = 0; k < 3; ++k) {
      const bool lo_first = a[k] <= b[k];
      const float near_k = lo_first ? a[k] : b[k];
      const float far_k = lo_first ? b[k] : a[k];
      if (k == 0 || near_k > tn) {
        tn = near_k;
        f = 2 * k + (lo_first ? 0 : 1);
      }
      tf = k == 0 ? far_k : std::min(tf, far_k);
    }
    if (tn <= tf && tn > 0.0f && tn < tt[i]) {
      tt[i] = tn;
      surf[i] = base + f;
    }
  }
#endif
}

}  // namespace

BoxWorld::BoxWorld(BoxWorldLayout layout, std::vector<Texture> textures)
    : layout_(std::move(layout)), textures_(std::move(textures)) {
  if (textures_.empty()) throw std::invalid_argument("BoxWorld: no textures");
  if (!((layout_.room_hi - layout_.room_lo).array() > 0.0).all()) throw std::invalid_argument("BoxWorld: empty room");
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
    s.texture = map.texture;
    s.inv_texel = static_cast<float>(1.0 / map.texel_m);
    s.normal = f / 2;
    if (s.normal == 2) {  // floor / ceiling
      s.axis_u = 0;
      s.axis_v = 1;
      s.sign_v = 1.0;
    } else {  // walls: horizontal coordinate along u, down along v
      s.axis_u = s.normal == 0 ? 1 : 0;
      s.axis_v = 2;
      s.sign_v = -1.0;
    }
    s.normal_W[s.normal] = 1.0f;
    s.du_W[s.axis_u] = s.inv_texel;
    s.dv_W[s.axis_v] = static_cast<float>(s.sign_v) * s.inv_texel;
    s.offset_u = map.offset_u;
    s.offset_v = map.offset_v;
    if (!(map.brightness > 0.0 && map.brightness <= 1.0))
      throw std::invalid_argument("BoxWorld: brightness not in (0, 1]");
    s.brightness = static_cast<float>(map.brightness);
    surfaces_.push_back(s);
  }
}

void BoxWorld::surfaceBase(int s, const Eigen::Vector3d& origin, float& base_u, float& base_v) const {
  const Surface& surface = surfaces_[static_cast<std::size_t>(s)];
  const Texture& texture = textures_[static_cast<std::size_t>(surface.texture)];
  const double inv_texel = static_cast<double>(surface.inv_texel);
  base_u = wrapTexels((origin[surface.axis_u] + surface.offset_u) * inv_texel, texture.width());
  base_v = wrapTexels((surface.sign_v * origin[surface.axis_v] + surface.offset_v) * inv_texel, texture.height());
}

void BoxWorld::prepare(const Eigen::Matrix3d& R_W_C, const Eigen::Vector3d& origin, Frame& frame) const {
  if (!origin.allFinite() || ((origin - layout_.room_lo).array() < 0.0).any() ||
      ((layout_.room_hi - origin).array() < 0.0).any())
    throw std::invalid_argument("BoxWorld: the camera must be inside the room");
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
  frame.spheres.resize(6 * layout_.blocks.size());
  for (std::size_t b = 0; b < layout_.blocks.size(); ++b) {
    const Eigen::Vector3d centre = 0.5 * (layout_.blocks[b].lo + layout_.blocks[b].hi) - origin;
    const double radius = 0.5 * (layout_.blocks[b].hi - layout_.blocks[b].lo).norm() * 1.001 + 1e-4;
    const double dist = centre.norm();
    float* sphere = frame.spheres.data() + 6 * b;
    sphere[0] = static_cast<float>(centre.x());
    sphere[1] = static_cast<float>(centre.y());
    sphere[2] = static_cast<float>(centre.z());
    sphere[3] = static_cast<float>(dist);
    const double sin_b = dist > radius ? radius / dist : 1.0;
    sphere[4] = dist > radius ? static_cast<float>(std::sqrt(1.0 - sin_b * sin_b)) : -2.0f;
    sphere[5] = static_cast<float>(sin_b);
  }
  frame.base_u.resize(surfaces_.size());
  frame.base_v.resize(surfaces_.size());
  for (std::size_t s = 0; s < surfaces_.size(); ++s)
    surfaceBase(static_cast<int>(s), origin, frame.base_u[s], frame.base_v[s]);
}

int BoxWorld::cull(const Frame& frame, const Eigen::Vector3f& axis_W, float cos_half, float sin_half, int* out) const {
  // A block may be hit only if its bounding sphere intersects the tile's cone of rays: the angle
  // between the axis and the centre is at most half + beta, cos(angle) >= cos(half + beta).
  int n = 0;
  const int blocks = static_cast<int>(layout_.blocks.size());
  const float* sphere = frame.spheres.data();
  for (int b = 0; b < blocks; ++b, sphere += 6) {
    const float cos_limit = sphere[4] < -1.0f ? -2.0f : cos_half * sphere[4] - sin_half * sphere[5];
    const float along = axis_W.x() * sphere[0] + axis_W.y() * sphere[1] + axis_W.z() * sphere[2];
    if (along >= cos_limit * sphere[3]) out[n++] = b;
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
    const int padded = (n + 3) & ~3;  // the intersection kernels work on groups of four rays
    for (int i = n; i < padded; ++i) {
      dx[i] = dx[0];
      dy[i] = dy[0];
      dz[i] = dz[0];
    }
    for (int i = 0; i < padded; ++i) {
      ix[i] = safeInverse(dx[i]);
      iy[i] = safeInverse(dy[i]);
      iz[i] = safeInverse(dz[i]);
    }
    roomExit(padded, ix, iy, iz, frame.room_lo.data(), frame.room_hi.data(), tt, surf);
    for (int c = 0; c < n_candidates; ++c) {
      const int b = candidates[c];
      blockEntry(padded, ix, iy, iz, frame.blocks.data() + 6 * b, 6 + 6 * b, tt, surf);
    }
    // Texture coordinates per ray, then the texture reads in runs of rays on the same surface
    // (usually long): the batch sampler does four at a time.
    const float* fp = tile.footprint + start;
    for (int i = 0; i < n; ++i) {
      const int s = surf[i];
      textureCoordinates(s, frame.base_u[static_cast<std::size_t>(s)], frame.base_v[static_cast<std::size_t>(s)], tt[i],
                         dx[i], dy[i], dz[i], fp[i], ix[i], iy[i], iz[i]);  // ix..iz reused: u, v, texels
    }
    float* out_radiance = radiance + start;
    float* values = accumulate ? dx : out_radiance;  // dx is free by now: scratch for this pose
    for (int i = 0; i < n;) {
      int end = i + 1;
      while (end < n && surf[end] == surf[i]) ++end;
      const Surface& surface = surfaces_[static_cast<std::size_t>(surf[i])];
      textures_[static_cast<std::size_t>(surface.texture)].sampleBatch(ix + i, iy + i, iz + i, end - i, values + i);
      if (surface.brightness != 1.0f)
        for (int k = i; k < end; ++k) values[k] *= surface.brightness;
      i = end;
    }
    if (accumulate)
      for (int i = 0; i < n; ++i) out_radiance[i] += values[i];
    std::copy_n(tt, n, range + start);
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
  float base_u = 0.0f, base_v = 0.0f, u = 0.0f, v = 0.0f, texels = 0.0f;
  surfaceBase(surface, origin, base_u, base_v);
  textureCoordinates(surface, base_u, base_v, static_cast<float>(range), static_cast<float>(unit.x()),
                     static_cast<float>(unit.y()), static_cast<float>(unit.z()), static_cast<float>(footprint), u, v,
                     texels);
  hit.range = range;
  const Surface& s = surfaces_[static_cast<std::size_t>(surface)];
  hit.radiance = textures_[static_cast<std::size_t>(s.texture)].sample(u, v, texels);
  if (s.brightness != 1.0f) hit.radiance *= s.brightness;
  return true;
}

}  // namespace dlvins::sim
