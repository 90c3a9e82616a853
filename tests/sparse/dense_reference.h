// Test-only oracle for the sparse engine: random sparse inputs and a naive dense conv3d (and its
// transpose) on the densified grid in double, following spconv's testSpConv3d (sparse vs dense).
// Dense grids are channels-last: index ((b*D + z)*H + y)*W + x, then channel.
#pragma once
#include <algorithm>
#include <cstdint>
#include <numeric>
#include <random>
#include <vector>

#include "lib/sparse/kernel_map.h"

namespace lsf::sparse::testing {

struct SparseInput {
    GridShape shape;
    std::vector<int32_t> coords;  // (n, 4)
    int64_t n = 0;
};

// Unique random active sites at the given density (fraction of all sites), at least min_sites.
inline SparseInput random_sites(const GridShape& s, double density, uint32_t seed, int64_t min_sites = 1) {
    std::mt19937 rng(seed);
    const int64_t total = int64_t(s.batch) * s.d * s.h * s.w;
    std::vector<int64_t> keys(static_cast<size_t>(total));
    std::iota(keys.begin(), keys.end(), 0);
    std::shuffle(keys.begin(), keys.end(), rng);
    SparseInput in;
    in.shape = s;
    in.n = std::min(total, std::max<int64_t>(min_sites, int64_t(density * double(total) + 0.5)));
    keys.resize(size_t(in.n));
    for (int64_t k : keys) {
        int32_t c[4];
        s.decode(k, c);
        in.coords.insert(in.coords.end(), c, c + 4);
    }
    return in;
}

template <class T> std::vector<T> random_values(size_t n, uint32_t seed, double lo = -1, double hi = 1) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(lo, hi);
    std::vector<T> v(n);
    for (auto& x : v) x = T(u(rng));
    return v;
}

inline int64_t dense_index(const GridShape& s, const int32_t* c) { return s.key(c[0], c[1], c[2], c[3]); }

// Dense (sites, C) from sparse rows.
inline std::vector<double> densify(const std::vector<double>& f, const std::vector<int32_t>& coords, int C,
                                   const GridShape& s) {
    std::vector<double> d(size_t(s.batch) * s.d * s.h * s.w * C, 0.0);
    for (size_t i = 0; i < coords.size() / 4; ++i)
        for (int c = 0; c < C; ++c) d[size_t(dense_index(s, &coords[4 * i])) * C + c] = f[i * C + c];
    return d;
}

// Dense conv3d: y[o] = sum_k x[o*s - p + k] . W[k], W (K, Cin, Cout). Returns (out sites, Cout).
inline std::vector<double> dense_conv(const std::vector<double>& x, const GridShape& is, int cin,
                                      const std::vector<double>& w, int cout, const ConvGeometry& g,
                                      const GridShape& os) {
    std::vector<double> y(size_t(os.batch) * os.d * os.h * os.w * cout, 0.0);
    for (int b = 0; b < os.batch; ++b)
        for (int z = 0; z < os.d; ++z)
            for (int yy = 0; yy < os.h; ++yy)
                for (int xx = 0; xx < os.w; ++xx) {
                    double* yo = &y[size_t(os.key(b, z, yy, xx)) * cout];
                    for (int k = 0; k < g.volume(); ++k) {
                        int kz = k / (g.ksize[1] * g.ksize[2]), ky = (k / g.ksize[2]) % g.ksize[1],
                            kx = k % g.ksize[2];
                        int iz = z * g.stride[0] - g.pad[0] + kz, iy = yy * g.stride[1] - g.pad[1] + ky,
                            ix = xx * g.stride[2] - g.pad[2] + kx;
                        if (!is.contains(b, iz, iy, ix)) continue;
                        const double* xi = &x[size_t(is.key(b, iz, iy, ix)) * cin];
                        const double* wk = &w[size_t(k) * cin * cout];
                        for (int ci = 0; ci < cin; ++ci)
                            for (int co = 0; co < cout; ++co) yo[co] += xi[ci] * wk[ci * cout + co];
                    }
                }
    return y;
}

// Transposed dense conv: y[i] += x[o] . W[k] whenever i = o*s - p + k; x on os, y on is.
// W (K, cx, cy). With W read as W[k]^T this is the input gradient of dense_conv.
inline std::vector<double> dense_conv_transposed(const std::vector<double>& x, const GridShape& os, int cx,
                                                 const std::vector<double>& w, int cy, bool w_transposed,
                                                 const ConvGeometry& g, const GridShape& is) {
    std::vector<double> y(size_t(is.batch) * is.d * is.h * is.w * cy, 0.0);
    for (int b = 0; b < os.batch; ++b)
        for (int z = 0; z < os.d; ++z)
            for (int yy = 0; yy < os.h; ++yy)
                for (int xx = 0; xx < os.w; ++xx) {
                    const double* xo = &x[size_t(os.key(b, z, yy, xx)) * cx];
                    for (int k = 0; k < g.volume(); ++k) {
                        int kz = k / (g.ksize[1] * g.ksize[2]), ky = (k / g.ksize[2]) % g.ksize[1],
                            kx = k % g.ksize[2];
                        int iz = z * g.stride[0] - g.pad[0] + kz, iy = yy * g.stride[1] - g.pad[1] + ky,
                            ix = xx * g.stride[2] - g.pad[2] + kx;
                        if (!is.contains(b, iz, iy, ix)) continue;
                        double* yi = &y[size_t(is.key(b, iz, iy, ix)) * cy];
                        const double* wk = &w[size_t(k) * cx * cy];
                        for (int a = 0; a < cx; ++a)
                            for (int c = 0; c < cy; ++c)
                                yi[c] += xo[a] * (w_transposed ? wk[c * cx + a] : wk[a * cy + c]);
                    }
                }
    return y;
}

// Dense weight gradient: dW[k] = sum_o x[o*s - p + k]^T . G[o], (K, cin, cout).
inline std::vector<double> dense_conv_dw(const std::vector<double>& x, const GridShape& is, int cin,
                                         const std::vector<double>& gy, int cout, const ConvGeometry& g,
                                         const GridShape& os) {
    std::vector<double> dw(size_t(g.volume()) * cin * cout, 0.0);
    for (int b = 0; b < os.batch; ++b)
        for (int z = 0; z < os.d; ++z)
            for (int yy = 0; yy < os.h; ++yy)
                for (int xx = 0; xx < os.w; ++xx) {
                    const double* go = &gy[size_t(os.key(b, z, yy, xx)) * cout];
                    for (int k = 0; k < g.volume(); ++k) {
                        int kz = k / (g.ksize[1] * g.ksize[2]), ky = (k / g.ksize[2]) % g.ksize[1],
                            kx = k % g.ksize[2];
                        int iz = z * g.stride[0] - g.pad[0] + kz, iy = yy * g.stride[1] - g.pad[1] + ky,
                            ix = xx * g.stride[2] - g.pad[2] + kx;
                        if (!is.contains(b, iz, iy, ix)) continue;
                        const double* xi = &x[size_t(is.key(b, iz, iy, ix)) * cin];
                        double* dk = &dw[size_t(k) * cin * cout];
                        for (int ci = 0; ci < cin; ++ci)
                            for (int co = 0; co < cout; ++co) dk[ci * cout + co] += xi[ci] * go[co];
                    }
                }
    return dw;
}

// max |a - b| / (1 + max |b|): a scale-aware error for float results against a double oracle.
template <class A, class B> double rel_err(const std::vector<A>& a, const std::vector<B>& b) {
    double m = 0, s = 0;
    for (size_t i = 0; i < a.size(); ++i) {
        m = std::max(m, std::abs(double(a[i]) - double(b[i])));
        s = std::max(s, std::abs(double(b[i])));
    }
    return m / (1.0 + s);
}

}  // namespace lsf::sparse::testing
