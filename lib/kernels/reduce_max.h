// Raw kernels for the max reduction over the middle axis of (outer, red, inner): the value and the
// first index of the maximum, and the backward scatter of the gradient to that index.
// Each output is written by one thread in index order, so results do not depend on the thread count.
// NaN compares false and is never chosen unless the whole slice is NaN (then index 0).
#pragma once
#include <cstdint>

namespace lsf::kernels {

// x (outer, red, inner) -> out (outer, inner), arg (outer, inner) = first index of the max. red >= 1.
template <class T>
void max_mid(const T* x, T* out, int64_t* arg, int64_t outer, int64_t red, int64_t inner) {
#pragma omp parallel for schedule(static) if (outer * red * inner > 65536)
    for (int64_t o = 0; o < outer; ++o) {
        const T* p = x + o * red * inner;
        T* q = out + o * inner;
        int64_t* a = arg + o * inner;
        for (int64_t i = 0; i < inner; ++i) {
            q[i] = p[i];
            a[i] = 0;
        }
        for (int64_t r = 1; r < red; ++r) {
            const T* row = p + r * inner;
            for (int64_t i = 0; i < inner; ++i)
                if (row[i] > q[i] || (q[i] != q[i] && row[i] == row[i])) {
                    q[i] = row[i];
                    a[i] = r;
                }
        }
    }
}

// dx (outer, red, inner) = 0 except dx[o, arg[o, i], i] = g[o, i].
template <class T>
void max_mid_backward(const T* g, const int64_t* arg, T* dx, int64_t outer, int64_t red, int64_t inner) {
#pragma omp parallel for schedule(static) if (outer * red * inner > 65536)
    for (int64_t o = 0; o < outer; ++o) {
        T* d = dx + o * red * inner;
        for (int64_t k = 0; k < red * inner; ++k) d[k] = T(0);
        for (int64_t i = 0; i < inner; ++i) d[arg[o * inner + i] * inner + i] = g[o * inner + i];
    }
}

}  // namespace lsf::kernels
