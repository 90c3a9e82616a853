// Raw kernels for elementwise ops with NumPy broadcasting. They know nothing about tensors or
// autograd: pointers, sizes and a plan of strides in. Each output element is written by exactly
// one thread, so results do not depend on the thread count.
#pragma once
#include <cstddef>
#include <cstdint>
#include <vector>

namespace lsf::kernels {

// Output shape and per-input element strides (0 on broadcast axes), aligned to the output rank.
struct BroadcastPlan {
    std::vector<int64_t> out_shape;
    std::vector<int64_t> stride_a, stride_b;
    int64_t numel = 0;
    bool same = false;  // a, b and out have one shape: a flat loop
};
BroadcastPlan broadcast_plan(const std::vector<int64_t>& a, const std::vector<int64_t>& b);

// out[i] = f(a[ia(i)], b[ib(i)]) over the plan; rows of the last axis are the parallel unit.
template <class T, class F>
void binary_broadcast(const T* a, const T* b, T* out, const BroadcastPlan& p, F f) {
    const int64_t n = p.numel;
    if (p.same) {
#pragma omp parallel for schedule(static) if (n > 32768)
        for (int64_t i = 0; i < n; ++i) out[i] = f(a[i], b[i]);
        return;
    }
    const int64_t rank = int64_t(p.out_shape.size());
    const int64_t inner = rank ? p.out_shape[size_t(rank - 1)] : 1;
    const int64_t ia_in = rank ? p.stride_a[size_t(rank - 1)] : 0, ib_in = rank ? p.stride_b[size_t(rank - 1)] : 0;
    const int64_t rows = inner ? n / inner : 0;
#pragma omp parallel for schedule(static) if (n > 32768)
    for (int64_t r = 0; r < rows; ++r) {
        int64_t oa = 0, ob = 0, rem = r;
        for (int64_t d = rank - 2; d >= 0; --d) {
            int64_t idx = rem % p.out_shape[size_t(d)];
            rem /= p.out_shape[size_t(d)];
            oa += idx * p.stride_a[size_t(d)];
            ob += idx * p.stride_b[size_t(d)];
        }
        T* o = out + r * inner;
        for (int64_t i = 0; i < inner; ++i) o[i] = f(a[oa + i * ia_in], b[ob + i * ib_in]);
    }
}

// out[i] = f(x[i]) for n elements.
template <class T, class F> void unary_map(const T* x, T* out, int64_t n, F f) {
#pragma omp parallel for schedule(static) if (n > 32768)
    for (int64_t i = 0; i < n; ++i) out[i] = f(x[i]);
}

// out[i] = f(x[i], y[i]) for n elements (same shapes; used by backward passes).
template <class T, class F> void binary_map(const T* x, const T* y, T* out, int64_t n, F f) {
#pragma omp parallel for schedule(static) if (n > 32768)
    for (int64_t i = 0; i < n; ++i) out[i] = f(x[i], y[i]);
}

// out[i] = f(x[i], y[i], z[i]) for n elements (same shapes; chain rule of unary ops).
template <class T, class F> void ternary_map(const T* x, const T* y, const T* z, T* out, int64_t n, F f) {
#pragma omp parallel for schedule(static) if (n > 32768)
    for (int64_t i = 0; i < n; ++i) out[i] = f(x[i], y[i], z[i]);
}

// Reduce x viewed as (outer, red, inner) over the middle axis: out (outer, inner).
// Each output sums its inputs in index order, whatever the thread count.
template <class T> void reduce_sum_mid(const T* x, T* out, int64_t outer, int64_t red, int64_t inner) {
    if (inner == 1) {
#pragma omp parallel for schedule(static) if (outer * red > 65536)
        for (int64_t o = 0; o < outer; ++o) {
            const T* p = x + o * red;
            T s = 0;
            for (int64_t r = 0; r < red; ++r) s += p[r];
            out[o] = s;
        }
        return;
    }
#pragma omp parallel for schedule(static) if (outer * red * inner > 65536)
    for (int64_t o = 0; o < outer; ++o) {
        T* q = out + o * inner;
        for (int64_t i = 0; i < inner; ++i) q[i] = 0;
        for (int64_t r = 0; r < red; ++r) {
            const T* p = x + (o * red + r) * inner;
            for (int64_t i = 0; i < inner; ++i) q[i] += p[i];
        }
    }
}

}  // namespace lsf::kernels
