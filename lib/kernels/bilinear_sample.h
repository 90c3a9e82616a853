// Raw kernels of bilinear_sample (lib/ops/ops_sample.cpp): torch grid_sample's bilinear rule with
// zero padding, in pixel coordinates. A point (px, py) has four taps, (x0, y0), (x0+1, y0),
// (x0, y0+1), (x0+1, y0+1) with x0 = floor(px), weights (1-fx)(1-fy), fx(1-fy), (1-fx)fy, fx fy;
// taps outside [0, W-1] x [0, H-1] have index -1 and are skipped. The forward writes each output
// element from one thread; the backward owns one (frame, channel) plane per thread and adds its
// rows in increasing order: no atomics, the same bits for any thread count.
#pragma once
#include <cmath>
#include <cstdint>
#include <vector>

namespace lsf::kernels {

// Taps of n points: idx[4 k + t] (plane offset y * W + x, or -1), w[4 k + t].
template <class T>
void bilinear_taps(const double* px, const double* py, int64_t n, int64_t H, int64_t W, int64_t* idx, T* w) {
    for (int64_t k = 0; k < n; ++k) {
        const double x0 = std::floor(px[k]), y0 = std::floor(py[k]), fx = px[k] - x0, fy = py[k] - y0;
        for (int t = 0; t < 4; ++t) {
            const int64_t xx = int64_t(x0) + (t & 1), yy = int64_t(y0) + (t >> 1);
            const bool in = xx >= 0 && xx < W && yy >= 0 && yy < H;
            idx[4 * k + t] = in ? yy * W + xx : -1;
            w[4 * k + t] = T((t & 1 ? fx : 1 - fx) * (t >> 1 ? fy : 1 - fy));
        }
    }
}

// x (B, C, HW); row n samples the P points [n P, (n+1) P) of frame[n]: out (N, C, P).
template <class T>
void bilinear_sample_forward(const T* x, int64_t C, int64_t HW, const int64_t* frame, int64_t N, int64_t P,
                             const int64_t* idx, const T* w, T* out) {
#pragma omp parallel for schedule(static) if (N * C * P > 32768)
    for (int64_t n = 0; n < N; ++n) {
        const T* plane = x + frame[n] * C * HW;
        const int64_t* ix = idx + n * P * 4;
        const T* wx = w + n * P * 4;
        T* o = out + n * C * P;
        for (int64_t c = 0; c < C; ++c, plane += HW, o += P)
            for (int64_t p = 0; p < P; ++p) {
                T acc = T(0);
                for (int t = 0; t < 4; ++t) {
                    const int64_t k = ix[p * 4 + t];
                    if (k >= 0) acc += wx[p * 4 + t] * plane[k];
                }
                o[p] = acc;
            }
    }
}

// The adjoint: dx (B, C, HW) = 0, then dx[frame[n], c, idx] += w * g[n, c, p], in increasing n.
template <class T>
void bilinear_sample_backward(const T* g, int64_t B, int64_t C, int64_t HW, const int64_t* frame, int64_t N,
                              int64_t P, const int64_t* idx, const T* w, T* dx) {
    std::vector<std::vector<int64_t>> rows(static_cast<size_t>(B));  // rows of each frame, in order
    for (int64_t n = 0; n < N; ++n) rows[size_t(frame[n])].push_back(n);
#pragma omp parallel for schedule(static) if (B * C * HW > 32768)
    for (int64_t bc = 0; bc < B * C; ++bc) {
        const int64_t b = bc / C, c = bc % C;
        T* plane = dx + bc * HW;
        for (int64_t i = 0; i < HW; ++i) plane[i] = T(0);
        for (int64_t n : rows[size_t(b)]) {
            const T* gr = g + (n * C + c) * P;
            const int64_t* ix = idx + n * P * 4;
            const T* wx = w + n * P * 4;
            for (int64_t p = 0; p < P; ++p)
                for (int t = 0; t < 4; ++t) {
                    const int64_t k = ix[p * 4 + t];
                    if (k >= 0) plane[k] += wx[p * 4 + t] * gr[p];
                }
        }
    }
}

}  // namespace lsf::kernels
