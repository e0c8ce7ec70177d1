#pragma once
/// \file
/// Math on GCC vectors of 16 floats (one AVX-512 register; two AVX2 or four SSE ones in the other
/// DLVINS_VECTOR_CLONES clones), for the loops written for the vectoriser. Vectors are passed by
/// reference: a by-value vector argument would change the ABI between the clones. Internal to dnn/.
#include <cstdint>
#include <cstring>

namespace dlvins::dnn {

using Vf16 = float __attribute__((vector_size(64)));
using Vi16 = int32_t __attribute__((vector_size(64)));

/// x = exp(x) for x <= 0 (values below -87 read as -87: exp(-87) ~ 1.6e-38, still normal).
/// 2^k exp(r), k = round(x / ln 2), r = x - k ln 2 (ln 2 in two parts), exp(r) by Cephes'
/// polynomial: about 1 ulp.
inline __attribute__((always_inline)) void expNonPositive(Vf16& x) {
  const Vf16 t = x > -87.f ? x : Vf16{} - 87.f;
  const Vi16 k = __builtin_convertvector(t * 1.44269504088896341f - 0.5f, Vi16);  // truncation of a value <= -0.5
  const Vf16 kf = __builtin_convertvector(k, Vf16);
  const Vf16 r = t - kf * 0.693359375f + kf * 2.12194440e-4f;
  Vf16 e = Vf16{} + 1.9875691500e-4f;
  e = e * r + 1.3981999507e-3f;
  e = e * r + 8.3334519073e-3f;
  e = e * r + 4.1665795894e-2f;
  e = e * r + 1.6666665459e-1f;
  e = e * r + 5.0000001201e-1f;
  e = e * r * r + r + 1.f;
  const Vi16 bits = (k + 127) << 23;
  Vf16 two_k;
  std::memcpy(&two_k, &bits, sizeof(Vf16));
  x = e * two_k;
}

}  // namespace dlvins::dnn
