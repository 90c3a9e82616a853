// conv2d_1x1_to_nhwc: see conv2d_1x1_nhwc.h.
#include "lib/kernels/conv2d_1x1_nhwc.h"

#include <algorithm>
#include <vector>

#include "lib/kernels/gemm.h"

namespace lsf::kernels {

template <class T>
void conv2d_1x1_to_nhwc(const T* x, const T* w, const T* b, int64_t B, int64_t C, int64_t HW, int64_t O, T* y) {
    const int64_t nt = 512, tiles = (HW + nt - 1) / nt;
#pragma omp parallel
    {
        std::vector<T> r(size_t(O * nt));  // this thread's (O, nt) tile
#pragma omp for collapse(2) schedule(static)
        for (int64_t bi = 0; bi < B; ++bi)
            for (int64_t t = 0; t < tiles; ++t) {
                const int64_t p0 = t * nt, np = std::min(nt, HW - p0);
                // Inside the parallel loop the GEMM runs on this thread only.
                gemm<T>(false, false, O, np, C, T(1), w, C, x + bi * C * HW + p0, HW, T(0), r.data(), nt);
                T* yt = y + (bi * HW + p0) * O;
                for (int64_t q = 0; q < np; ++q)
                    for (int64_t o = 0; o < O; ++o) yt[q * O + o] = r[size_t(o * nt + q)] + (b ? b[o] : T(0));
            }
    }
}

template void conv2d_1x1_to_nhwc<float>(const float*, const float*, const float*, int64_t, int64_t, int64_t, int64_t,
                                        float*);
template void conv2d_1x1_to_nhwc<double>(const double*, const double*, const double*, int64_t, int64_t, int64_t,
                                         int64_t, double*);

}  // namespace lsf::kernels
