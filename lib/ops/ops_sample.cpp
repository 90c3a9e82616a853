// bilinear_sample: bilinear sampling of (B, C, H, W) maps at given pixel positions (torch
// grid_sample, bilinear, zeros padding), forward and backward (to the map) side by side. The
// kernels and the tap rule are lib/kernels/bilinear_sample.h. Used by the BEV ROI grid pooling
// (detectors/roi_heads/roi_grid_pool.h), where the gradient reaches the BEV map.
#include <memory>

#include "lib/kernels/bilinear_sample.h"
#include "lib/ops/dispatch.h"
#include "lib/ops/ops.h"

namespace lsf {

Tensor bilinear_sample(const Tensor& x, const std::vector<int64_t>& frame, const std::vector<double>& px,
                       const std::vector<double>& py) {
    LSF_CHECK(x.dim() == 4, "bilinear_sample: expected a (B, C, H, W) map, got %s", x.str().c_str());
    const int64_t B = x.size(0), C = x.size(1), H = x.size(2), W = x.size(3), N = int64_t(frame.size());
    LSF_CHECK(px.size() == py.size() && (N == 0 ? px.empty() : px.size() % size_t(N) == 0),
              "bilinear_sample: %zu x and %zu y coordinates for %lld rows", px.size(), py.size(), (long long)N);
    const int64_t P = N == 0 ? 0 : int64_t(px.size()) / N;
    for (int64_t n = 0; n < N; ++n)
        LSF_CHECK(frame[size_t(n)] >= 0 && frame[size_t(n)] < B, "bilinear_sample: row %lld samples frame %lld of %lld",
                  (long long)n, (long long)frame[size_t(n)], (long long)B);
    Tensor out = Tensor::empty({N, C, P}, x.dtype());
    auto idx = std::make_shared<std::vector<int64_t>>(px.size() * 4);
    LSF_DISPATCH_FLOAT(x.dtype(), T, {
        auto w = std::make_shared<std::vector<T>>(px.size() * 4);
        kernels::bilinear_taps<T>(px.data(), py.data(), int64_t(px.size()), H, W, idx->data(), w->data());
        kernels::bilinear_sample_forward(x.data<T>(), C, H * W, frame.data(), N, P, idx->data(), w->data(),
                                         out.data<T>());
        if (needs_grad(x))
            record(out, Op::bilinear_sample, {x}, [idx, w, frame, shape = x.shape(), N, P](const Tensor& g) -> Grads {
                Tensor dx = Tensor::empty(shape, g.dtype());
                kernels::bilinear_sample_backward(g.data<T>(), shape[0], shape[1], shape[2] * shape[3],
                                                  frame.data(), N, P, idx->data(), w->data(), dx.data<T>());
                return {dx};
            });
    });
    return out;
}

}  // namespace lsf
