// Point ops that record a backward: group_gather (the grouping_operation of OpenPCDet's
// pointnet2_stack, with the empty-ball mask folded in as index -1) and bilinear_interpolate (PV-RCNN's
// bilinear_interpolate_torch of a BEV map at keypoints). Plain loops; forward parallel over output
// rows, backward parallel over owned targets (rows of dx / channels of the map) so every sum runs
// in a fixed order whatever the thread count: no atomics.
#include <algorithm>
#include <cmath>
#include <vector>

#include "lib/ops/dispatch.h"
#include "lib/ops/ops.h"

namespace lsf {
namespace {

// dx (N, C) = sum over k with index[k] == n of g[k, :], in ascending k (CSR of the inverse map).
template <class T> void group_gather_backward(const T* g, const int64_t* idx, int64_t K, int64_t N, int64_t C, T* dx) {
    std::vector<int64_t> start(size_t(N) + 1, 0), items;
    for (int64_t k = 0; k < K; ++k)
        if (idx[k] >= 0) ++start[size_t(idx[k]) + 1];
    for (int64_t n = 0; n < N; ++n) start[size_t(n) + 1] += start[size_t(n)];
    items.resize(size_t(start[size_t(N)]));
    std::vector<int64_t> fill(start.begin(), start.end() - 1);
    for (int64_t k = 0; k < K; ++k)
        if (idx[k] >= 0) items[size_t(fill[size_t(idx[k])]++)] = k;
#pragma omp parallel for schedule(static) if (K * C > 65536)
    for (int64_t n = 0; n < N; ++n) {
        T* d = dx + n * C;
        for (int64_t c = 0; c < C; ++c) d[c] = T(0);
        for (int64_t j = start[size_t(n)]; j < start[size_t(n) + 1]; ++j) {
            const T* src = g + items[size_t(j)] * C;
            for (int64_t c = 0; c < C; ++c) d[c] += src[c];
        }
    }
}

template <class T> void group_gather_forward(const T* px, const int64_t* idx, int64_t K, int64_t C, T* po) {
#pragma omp parallel for schedule(static) if (K * C > 65536)
    for (int64_t k = 0; k < K; ++k) {
        T* o = po + k * C;
        if (idx[k] < 0) {
            for (int64_t c = 0; c < C; ++c) o[c] = T(0);
        } else {
            const T* s = px + idx[k] * C;
            for (int64_t c = 0; c < C; ++c) o[c] = s[c];
        }
    }
}

// The four clamped corners and weights of one point (OpenPCDet bilinear_interpolate_torch).
template <class T> struct Corners {
    int64_t x0, x1, y0, y1;
    T wa, wb, wc, wd;
};
template <class T> Corners<T> corners_of(T x, T y, int64_t H, int64_t W) {
    Corners<T> c;
    const int64_t fx = int64_t(std::floor(x)), fy = int64_t(std::floor(y));
    c.x0 = std::min(std::max(fx, int64_t(0)), W - 1);
    c.x1 = std::min(std::max(fx + 1, int64_t(0)), W - 1);
    c.y0 = std::min(std::max(fy, int64_t(0)), H - 1);
    c.y1 = std::min(std::max(fy + 1, int64_t(0)), H - 1);
    c.wa = (T(c.x1) - x) * (T(c.y1) - y);
    c.wb = (T(c.x1) - x) * (y - T(c.y0));
    c.wc = (x - T(c.x0)) * (T(c.y1) - y);
    c.wd = (x - T(c.x0)) * (y - T(c.y0));
    return c;
}

// Frame of every point from per-frame counts.
std::vector<int64_t> frame_of_points(const std::vector<int64_t>& cnt, int64_t N, int64_t B) {
    LSF_CHECK(int64_t(cnt.size()) == B, "bilinear_interpolate: %zu frame counts for a map of %lld frames", cnt.size(),
              (long long)B);
    std::vector<int64_t> f;
    f.reserve(size_t(N));
    for (int64_t b = 0; b < B; ++b) {
        LSF_CHECK(cnt[size_t(b)] >= 0, "bilinear_interpolate: negative count for frame %lld", (long long)b);
        f.insert(f.end(), size_t(cnt[size_t(b)]), b);
    }
    LSF_CHECK(int64_t(f.size()) == N, "bilinear_interpolate: frame counts sum to %zu, points are %lld", f.size(),
              (long long)N);
    return f;
}

template <class T>
void bilinear_forward(const T* map, const T* xy, const int64_t* frame, int64_t N, int64_t C, int64_t H, int64_t W,
                      T* out) {
#pragma omp parallel for schedule(static) if (N * C > 65536)
    for (int64_t n = 0; n < N; ++n) {
        const Corners<T> k = corners_of<T>(xy[2 * n], xy[2 * n + 1], H, W);
        const T* m = map + frame[n] * C * H * W;
        T* o = out + n * C;
        for (int64_t c = 0; c < C; ++c) {
            const T* mc = m + c * H * W;
            o[c] = mc[k.y0 * W + k.x0] * k.wa + mc[k.y1 * W + k.x0] * k.wb + mc[k.y0 * W + k.x1] * k.wc +
                   mc[k.y1 * W + k.x1] * k.wd;
        }
    }
}

// dmap (B, C, H, W): each channel is owned by one thread and visits the points in order.
template <class T>
void bilinear_backward(const T* g, const T* xy, const int64_t* frame, int64_t N, int64_t B, int64_t C, int64_t H,
                       int64_t W, T* dmap) {
    std::vector<Corners<T>> ks(static_cast<size_t>(N));
    for (int64_t n = 0; n < N; ++n) ks[size_t(n)] = corners_of<T>(xy[2 * n], xy[2 * n + 1], H, W);
    for (int64_t i = 0; i < B * C * H * W; ++i) dmap[i] = T(0);
#pragma omp parallel for schedule(static) if (N * C > 65536)
    for (int64_t c = 0; c < C; ++c) {
        for (int64_t n = 0; n < N; ++n) {
            const Corners<T>& k = ks[size_t(n)];
            T* d = dmap + (frame[n] * C + c) * H * W;
            const T gv = g[n * C + c];
            d[k.y0 * W + k.x0] += gv * k.wa;
            d[k.y1 * W + k.x0] += gv * k.wb;
            d[k.y0 * W + k.x1] += gv * k.wc;
            d[k.y1 * W + k.x1] += gv * k.wd;
        }
    }
}

}  // namespace

Tensor group_gather(const Tensor& x, const Tensor& index) {
    LSF_CHECK(x.dim() == 2, "group_gather: x must be (N, C), got %s", x.str().c_str());
    LSF_CHECK(index.dim() == 1 && index.dtype() == DType::i64, "group_gather: index must be i64 (K), got %s",
              index.str().c_str());
    const int64_t N = x.size(0), C = x.size(1), K = index.numel();
    const int64_t* idx = index.data<int64_t>();
    for (int64_t k = 0; k < K; ++k)
        LSF_CHECK(idx[k] >= -1 && idx[k] < N, "group_gather: index[%lld] = %lld out of range [-1, %lld)",
                  (long long)k, (long long)idx[k], (long long)N);
    Tensor out = Tensor::empty({K, C}, x.dtype());
    LSF_DISPATCH_FLOAT(x.dtype(), T, { group_gather_forward<T>(x.data<T>(), idx, K, C, out.data<T>()); });
    if (needs_grad(x)) {
        Tensor keep = index.clone();
        record(out, Op::group_gather, {x}, [keep, N, C](const Tensor& g) -> Grads {
            Tensor dx = Tensor::empty({N, C}, g.dtype());
            LSF_DISPATCH_FLOAT(g.dtype(), T, {
                group_gather_backward<T>(g.data<T>(), keep.data<int64_t>(), keep.numel(), N, C, dx.data<T>());
            });
            return {dx};
        });
    }
    return out;
}

Tensor bilinear_interpolate(const Tensor& map, const Tensor& xy_in, const std::vector<int64_t>& frame_cnt) {
    LSF_CHECK(map.dim() == 4, "bilinear_interpolate: map must be (B, C, H, W), got %s", map.str().c_str());
    LSF_CHECK(xy_in.dim() == 2 && xy_in.size(1) == 2, "bilinear_interpolate: xy must be (N, 2), got %s",
              xy_in.str().c_str());
    const int64_t B = map.size(0), C = map.size(1), H = map.size(2), W = map.size(3), N = xy_in.size(0);
    LSF_CHECK(H > 0 && W > 0, "bilinear_interpolate: empty map %s", map.str().c_str());
    const Tensor xy = xy_in.dtype() == map.dtype() ? xy_in.clone() : xy_in.to(map.dtype());
    const std::vector<int64_t> frame = frame_of_points(frame_cnt, N, B);
    Tensor out = Tensor::empty({N, C}, map.dtype());
    LSF_DISPATCH_FLOAT(map.dtype(), T, {
        bilinear_forward<T>(map.data<T>(), xy.data<T>(), frame.data(), N, C, H, W, out.data<T>());
    });
    if (needs_grad(map))
        record(out, Op::bilinear_interpolate, {map}, [xy, frame, shape = map.shape()](const Tensor& g) -> Grads {
            Tensor dmap = Tensor::empty(shape, g.dtype());
            LSF_DISPATCH_FLOAT(g.dtype(), T, {
                bilinear_backward<T>(g.data<T>(), xy.data<T>(), frame.data(), int64_t(frame.size()), shape[0],
                                     shape[1], shape[2], shape[3], dmap.data<T>());
            });
            return {dmap};
        });
    return out;
}

}  // namespace lsf
