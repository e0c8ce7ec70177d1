#include "dlvins/dnn/gemm.h"

#include <torch/torch.h>

#if defined(DLVINS_WITH_ONEDNN)
#include <dnnl.h>
#endif

#include "dlvins/core/error.h"

namespace dlvins::dnn {

void sgemm(bool trans_a, bool trans_b, int64_t M, int64_t N, int64_t K, float alpha, const float* A, int64_t lda,
           const float* B, int64_t ldb, float beta, float* C, int64_t ldc) {
  if (M == 0 || N == 0) return;
#if defined(DLVINS_WITH_ONEDNN)
  if (dnnl_sgemm(trans_a ? 'T' : 'N', trans_b ? 'T' : 'N', M, N, K, alpha, A, lda, B, ldb, beta, C, ldc) !=
      dnnl_success)
    throw std::runtime_error("dnnl_sgemm failed");
#else
  const auto a = torch::from_blob(const_cast<float*>(A), {trans_a ? K : M, trans_a ? M : K}, {lda, 1});
  const auto b = torch::from_blob(const_cast<float*>(B), {trans_b ? N : K, trans_b ? K : N}, {ldb, 1});
  auto c = torch::from_blob(C, {M, N}, {ldc, 1});
  const auto prod = torch::mm(trans_a ? a.t() : a, trans_b ? b.t() : b);
  if (beta == 0.0f)
    c.copy_(prod * alpha);
  else
    c.mul_(beta).add_(prod, alpha);
#endif
}

torch::Tensor linear(const torch::Tensor& x, const torch::Tensor& wt, const torch::Tensor& bias) {
  const auto xc = x.contiguous();
  const int64_t T = xc.size(0), in = xc.size(1), out = wt.size(1);
  auto y = bias.unsqueeze(0).expand({T, out}).contiguous();
  sgemm(false, false, T, out, in, 1.0f, xc.data_ptr<float>(), in, wt.data_ptr<float>(), out, 1.0f, y.data_ptr<float>(),
        out);
  return y;
}

}  // namespace dlvins::dnn
