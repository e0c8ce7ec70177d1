#pragma once
/// \file
/// Compiling loops for the CPU they run on (internal to dnn/).
///
/// DLVINS_VECTOR_CLONES: a function attribute for loops written for the auto-vectoriser. GCC
/// compiles AVX-512 (x86-64-v4) and AVX2 (x86-64-v3) clones besides the baseline one and picks one
/// at load time by the CPU (ifunc dispatch; the build itself targets baseline x86-64). Elsewhere it
/// is empty: one plain version.
///
/// DLVINS_LANE_DISPATCH: for kernels written with GCC vectors (vector_math.h), whose width must
/// match the CPU's registers (a 16-float vector on AVX2 is lowered to spills: 40x slower, measured).
/// `name##Impl<L>` is a template on the lane count, declared DLVINS_LANE_KERNEL (always inlined:
/// an out-of-line instance would be compiled for the baseline target); the macro defines `name`
/// running it with 16 lanes compiled for AVX-512, 8 for AVX2 + FMA, or 4 for the baseline, by
/// vectorLanes().

#include <cstdint>

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define DLVINS_VECTOR_CLONES __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#define DLVINS_TARGET_AVX512 __attribute__((target("arch=x86-64-v4")))
#define DLVINS_TARGET_AVX2 __attribute__((target("arch=x86-64-v3")))
#else
#define DLVINS_VECTOR_CLONES
#define DLVINS_TARGET_AVX512
#define DLVINS_TARGET_AVX2
#endif

#define DLVINS_LANE_KERNEL inline __attribute__((always_inline))

namespace dlvins::dnn {

/// Floats per vector for DLVINS_LANE_DISPATCH kernels: 16 (AVX-512), 8 (AVX2 + FMA) or 4 (older
/// x86, other architectures). DLVINS_VECTOR_LANES=4|8 in the environment, or setVectorLanes (for
/// tests and benchmarks), lowers it; it never exceeds what the CPU has.
int vectorLanes();
/// Sets the lanes (clamped to what the CPU has; 0 = the CPU's own); returns the value in effect.
int setVectorLanes(int lanes);

}  // namespace dlvins::dnn

#define DLVINS_LANE_DISPATCH(name, params, args)                          \
  DLVINS_TARGET_AVX512 void name##Lanes16 params { name##Impl<16> args; } \
  DLVINS_TARGET_AVX2 void name##Lanes8 params { name##Impl<8> args; }     \
  void name##Lanes4 params { name##Impl<4> args; }                        \
  void name params {                                                      \
    switch (::dlvins::dnn::vectorLanes()) {                               \
      case 16:                                                            \
        name##Lanes16 args;                                               \
        break;                                                            \
      case 8:                                                             \
        name##Lanes8 args;                                                \
        break;                                                            \
      default:                                                            \
        name##Lanes4 args;                                                \
    }                                                                     \
  }
