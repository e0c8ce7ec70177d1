#pragma once
/// \file
/// DLVINS_VECTOR_CLONES: a function attribute for loops written for the vectoriser. GCC compiles
/// AVX-512 (x86-64-v4) and AVX2 (x86-64-v3) clones besides the baseline one and picks one at load
/// time by the CPU (ifunc dispatch; the build itself targets baseline x86-64). Elsewhere it is
/// empty: one plain version. Internal to dnn/.

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define DLVINS_VECTOR_CLONES __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define DLVINS_VECTOR_CLONES
#endif
