#pragma once
/// \file
/// GCC vectors of L floats and math on them, for the DLVINS_LANE_DISPATCH kernels (vector_clones.h):
/// L = 16 is one AVX-512 register, 8 one AVX2 register, 4 one SSE / NEON register. Vectors are
/// passed by reference: a by-value vector argument would change the ABI between targets.
/// Internal to dnn/.
#include <cstdint>
#include <cstring>

namespace dlvins::dnn {

template <int L>
struct Lanes {
  typedef float F __attribute__((vector_size(4 * L)));
  typedef int32_t I __attribute__((vector_size(4 * L)));
};

/// x = exp(x) for x <= 0 (values below -87 read as -87: exp(-87) ~ 1.6e-38, still normal).
/// 2^k exp(r), k = round(x / ln 2), r = x - k ln 2 (ln 2 in two parts), exp(r) by Cephes'
/// polynomial: about 1 ulp.
template <int L>
inline __attribute__((always_inline)) void expNonPositive(typename Lanes<L>::F& x) {
  using V = typename Lanes<L>::F;
  using I = typename Lanes<L>::I;
  const V t = x > -87.f ? x : V{} - 87.f;
  const I k = __builtin_convertvector(t * 1.44269504088896341f - 0.5f, I);  // truncation of a value <= -0.5
  const V kf = __builtin_convertvector(k, V);
  const V r = t - kf * 0.693359375f + kf * 2.12194440e-4f;
  V e = V{} + 1.9875691500e-4f;
  e = e * r + 1.3981999507e-3f;
  e = e * r + 8.3334519073e-3f;
  e = e * r + 4.1665795894e-2f;
  e = e * r + 1.6666665459e-1f;
  e = e * r + 5.0000001201e-1f;
  e = e * r * r + r + 1.f;
  const I bits = (k + 127) << 23;
  V two_k;
  std::memcpy(&two_k, &bits, sizeof(V));
  x = e * two_k;
}

}  // namespace dlvins::dnn
