#pragma once
/// \file
/// Single-precision GEMM for the transformer matchers. Debian's LibTorch runs at::mm on the system
/// BLAS (BLAS_INFO=generic: ATLAS here, ~24 GFLOP/s on 2 threads); oneDNN's sgemm (the library
/// LibTorch already links) reaches ~200 GFLOP/s per core on AVX-512. With DLVINS_WITH_ONEDNN the
/// calls go to dnnl_sgemm, else to ATen. Internal to dnn/ (includes torch).

#include <cstdint>

#include <torch/types.h>

namespace dlvins::dnn {

/// C = alpha op(A) op(B) + beta C, all row-major with leading dimensions lda / ldb / ldc (elements);
/// op(A) is M x K, op(B) K x N. Threads: oneDNN's own (one when called inside a parallel region).
void sgemm(bool trans_a, bool trans_b, int64_t M, int64_t N, int64_t K, float alpha, const float* A, int64_t lda,
           const float* B, int64_t ldb, float beta, float* C, int64_t ldc);

/// x [T, in] (contiguous) times wt [in, out] plus bias [out] -> [T, out].
torch::Tensor linear(const torch::Tensor& x, const torch::Tensor& wt, const torch::Tensor& bias);

/// `count` independent GEMMs run in parallel (one thread each), the g-th on A + g_a(g), B + g_b(g), C + g_c(g).
template <class Offsets>
void batchedSgemm(int64_t count, bool trans_a, bool trans_b, int64_t M, int64_t N, int64_t K, const float* A,
                  int64_t lda, const float* B, int64_t ldb, float* C, int64_t ldc, Offsets offsets);

}  // namespace dlvins::dnn

#include <ATen/Parallel.h>

template <class Offsets>
void dlvins::dnn::batchedSgemm(int64_t count, bool trans_a, bool trans_b, int64_t M, int64_t N, int64_t K,
                               const float* A, int64_t lda, const float* B, int64_t ldb, float* C, int64_t ldc,
                               Offsets offsets) {
  at::parallel_for(0, count, 1, [&](int64_t begin, int64_t end) {
    for (int64_t g = begin; g < end; ++g) {
      const auto [oa, ob, oc] = offsets(g);
      sgemm(trans_a, trans_b, M, N, K, 1.0f, A + oa, lda, B + ob, ldb, 0.0f, C + oc, ldc);
    }
  });
}
