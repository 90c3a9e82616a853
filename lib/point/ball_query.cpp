// Stacked ball query: OpenPCDet's kernel as a plain loop (the reference) and the grid path. The grid
// of one frame sorts (cell, index) keys; a centre looks at the 3 x 3 x 3 cells around its own (cell
// side >= radius, so every hit is there), keeps per cell the first nsample hits in index order (no
// later hit of that cell can be among the first nsample overall), sorts the <= 27 * nsample
// candidates and keeps the first nsample: the brute-force answer, in the same order.
#include "lib/point/ball_query.h"

#include <algorithm>
#include <cmath>

#include "lib/core/check.h"

namespace lsf::point {
namespace {

inline float dist2(float cx, float cy, float cz, const float* p) {
    return (cx - p[0]) * (cx - p[0]) + (cy - p[1]) * (cy - p[1]) + (cz - p[2]) * (cz - p[2]);
}

std::vector<int64_t> starts_of(const std::vector<int64_t>& cnt) {
    std::vector<int64_t> s(cnt.size() + 1, 0);
    for (size_t b = 0; b < cnt.size(); ++b) s[b + 1] = s[b] + cnt[b];
    return s;
}

void check_inputs(const Tensor& xyz, const std::vector<int64_t>& xyz_cnt, const Tensor& centres,
                  const std::vector<int64_t>& centre_cnt, float radius, int64_t nsample) {
    LSF_CHECK(xyz.dim() == 2 && xyz.size(1) == 3 && xyz.dtype() == DType::f32,
              "ball_query: xyz must be f32 (N, 3), got %s", xyz.str().c_str());
    LSF_CHECK(centres.dim() == 2 && centres.size(1) == 3 && centres.dtype() == DType::f32,
              "ball_query: centres must be f32 (M, 3), got %s", centres.str().c_str());
    LSF_CHECK(xyz_cnt.size() == centre_cnt.size(), "ball_query: %zu point frames vs %zu centre frames",
              xyz_cnt.size(), centre_cnt.size());
    LSF_CHECK(radius > 0 && nsample > 0, "ball_query: radius %g and nsample %lld must be positive", double(radius),
              (long long)nsample);
    for (size_t b = 0; b < xyz_cnt.size(); ++b)
        LSF_CHECK(xyz_cnt[b] >= 0 && xyz_cnt[b] < (int64_t(1) << 31) && centre_cnt[b] >= 0,
                  "ball_query: bad counts %lld / %lld in frame %zu", (long long)xyz_cnt[b], (long long)centre_cnt[b], b);
    LSF_CHECK(starts_of(xyz_cnt).back() == xyz.size(0) && starts_of(centre_cnt).back() == centres.size(0),
              "ball_query: frame counts do not sum to the rows of %s / %s", xyz.str().c_str(), centres.str().c_str());
}

BallQueryResult make_result(int64_t M, int64_t nsample) {
    return {Tensor::zeros({M, nsample}, DType::i32), Tensor::zeros({M}, DType::u8)};
}

// Slots of one centre from its hits in ascending index order (OpenPCDet's padding with the first).
void write_row(const int32_t* hits, int64_t cnt, int64_t nsample, int32_t* row, uint8_t* empty) {
    if (cnt == 0) {
        *empty = 1;  // the row stays 0 (OpenPCDet: idx[0] = -1, then idx[empty] = 0)
        return;
    }
    for (int64_t l = 0; l < nsample; ++l) row[l] = l < cnt ? hits[l] : hits[0];
}

// One frame's points bucketed by cell: sorted (cell << 32 | index) keys.
struct Grid {
    double o[3] = {0, 0, 0}, s = 1;
    int64_t n[3] = {1, 1, 1};
    std::vector<uint64_t> keys;
    int64_t cell(int64_t ix, int64_t iy, int64_t iz) const { return (ix * n[1] + iy) * n[2] + iz; }
};

Grid build_grid(const float* p, int64_t N, float radius) {
    Grid g;
    double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
    for (int64_t k = 0; k < N; ++k)
        for (int a = 0; a < 3; ++a) {
            lo[a] = std::min(lo[a], double(p[k * 3 + a]));
            hi[a] = std::max(hi[a], double(p[k * 3 + a]));
        }
    g.s = double(radius) * (1 + 1e-4);  // margin over float rounding of d2 < r2
    for (;;) {
        double cells = 1;
        for (int a = 0; a < 3; ++a) {
            g.o[a] = lo[a];
            g.n[a] = int64_t(std::floor((hi[a] - lo[a]) / g.s)) + 1;
            cells *= double(g.n[a]);
        }
        if (cells < double(int64_t(1) << 31)) break;
        g.s *= 2;  // a larger cell is still correct, only slower
    }
    g.keys.resize(size_t(N));
    for (int64_t k = 0; k < N; ++k) {
        int64_t c[3];
        for (int a = 0; a < 3; ++a)
            c[a] = std::min(g.n[a] - 1, std::max<int64_t>(0, int64_t(std::floor((double(p[k * 3 + a]) - g.o[a]) / g.s))));
        g.keys[size_t(k)] = (uint64_t(g.cell(c[0], c[1], c[2])) << 32) | uint64_t(k);
    }
    std::sort(g.keys.begin(), g.keys.end());
    return g;
}

// The hits of one centre in index order, at most nsample of them; returns the count.
int64_t query_grid(const Grid& g, const float* p, const float* c, float r2, int64_t nsample, std::vector<int32_t>& buf) {
    int64_t lo[3], hi[3];
    for (int a = 0; a < 3; ++a) {
        const double f = std::floor((double(c[a]) - g.o[a]) / g.s);
        const double fc = std::min(double(g.n[a]) + 1, std::max(-2.0, f));
        lo[a] = std::max<int64_t>(0, int64_t(fc) - 1);
        hi[a] = std::min<int64_t>(g.n[a] - 1, int64_t(fc) + 1);
        if (lo[a] > hi[a]) return 0;
    }
    buf.clear();
    for (int64_t ix = lo[0]; ix <= hi[0]; ++ix)
        for (int64_t iy = lo[1]; iy <= hi[1]; ++iy) {
            const uint64_t first = uint64_t(g.cell(ix, iy, lo[2])), last = uint64_t(g.cell(ix, iy, hi[2]));
            auto it = std::lower_bound(g.keys.begin(), g.keys.end(), first << 32);
            uint64_t cur = first;
            int64_t in_cell = 0;
            for (; it != g.keys.end() && (*it >> 32) <= last; ++it) {
                if ((*it >> 32) != cur) {
                    cur = *it >> 32;
                    in_cell = 0;
                }
                if (in_cell >= nsample) {  // the rest of this cell cannot be among the first nsample
                    it = std::lower_bound(it, g.keys.end(), (cur + 1) << 32) - 1;
                    continue;
                }
                const int32_t k = int32_t(*it & 0xffffffffu);
                if (dist2(c[0], c[1], c[2], p + int64_t(k) * 3) < r2) {
                    buf.push_back(k);
                    ++in_cell;
                }
            }
        }
    const int64_t cnt = std::min<int64_t>(nsample, int64_t(buf.size()));
    std::partial_sort(buf.begin(), buf.begin() + cnt, buf.end());
    return cnt;
}

}  // namespace

BallQueryResult ball_query_reference(const Tensor& xyz, const std::vector<int64_t>& xyz_cnt, const Tensor& centres,
                                     const std::vector<int64_t>& centre_cnt, float radius, int64_t nsample) {
    check_inputs(xyz, xyz_cnt, centres, centre_cnt, radius, nsample);
    BallQueryResult r = make_result(centres.size(0), nsample);
    const std::vector<int64_t> ps = starts_of(xyz_cnt), cs = starts_of(centre_cnt);
    const float r2 = radius * radius;
    std::vector<int32_t> hits(static_cast<size_t>(nsample));
    for (size_t b = 0; b < xyz_cnt.size(); ++b) {
        const float* p = xyz.data<float>() + ps[b] * 3;
        for (int64_t m = cs[b]; m < cs[b + 1]; ++m) {
            const float* c = centres.data<float>() + m * 3;
            int64_t cnt = 0;
            for (int64_t k = 0; k < xyz_cnt[b] && cnt < nsample; ++k)
                if (dist2(c[0], c[1], c[2], p + k * 3) < r2) hits[size_t(cnt++)] = int32_t(k);
            write_row(hits.data(), cnt, nsample, r.idx.data<int32_t>() + m * nsample, r.empty.data<uint8_t>() + m);
        }
    }
    return r;
}

BallQueryResult ball_query(const Tensor& xyz, const std::vector<int64_t>& xyz_cnt, const Tensor& centres,
                           const std::vector<int64_t>& centre_cnt, float radius, int64_t nsample) {
    check_inputs(xyz, xyz_cnt, centres, centre_cnt, radius, nsample);
    BallQueryResult r = make_result(centres.size(0), nsample);
    const std::vector<int64_t> ps = starts_of(xyz_cnt), cs = starts_of(centre_cnt);
    const float r2 = radius * radius;
    for (size_t b = 0; b < xyz_cnt.size(); ++b) {
        const float* p = xyz.data<float>() + ps[b] * 3;
        if (xyz_cnt[b] == 0) {
            for (int64_t m = cs[b]; m < cs[b + 1]; ++m) r.empty.data<uint8_t>()[m] = 1;
            continue;
        }
        const Grid g = build_grid(p, xyz_cnt[b], radius);
        const int64_t m0 = cs[b], m1 = cs[b + 1];
        int32_t* idx = r.idx.data<int32_t>();
        uint8_t* empty = r.empty.data<uint8_t>();
#pragma omp parallel if (m1 - m0 > 64)
        {
            std::vector<int32_t> buf;
            buf.reserve(size_t(27 * nsample));
#pragma omp for schedule(static)
            for (int64_t m = m0; m < m1; ++m) {
                const int64_t cnt = query_grid(g, p, centres.data<float>() + m * 3, r2, nsample, buf);
                write_row(buf.data(), cnt, nsample, idx + m * nsample, empty + m);
            }
        }
    }
    return r;
}

Tensor ball_query_global_index(const BallQueryResult& q, const std::vector<int64_t>& xyz_cnt,
                               const std::vector<int64_t>& centre_cnt) {
    const int64_t M = q.idx.size(0), S = q.idx.size(1);
    const std::vector<int64_t> ps = starts_of(xyz_cnt), cs = starts_of(centre_cnt);
    LSF_CHECK(cs.back() == M, "ball_query_global_index: centre counts sum to %lld, result has %lld rows",
              (long long)cs.back(), (long long)M);
    Tensor g = Tensor::empty({M * S}, DType::i64);
    for (size_t b = 0; b < centre_cnt.size(); ++b)
        for (int64_t m = cs[b]; m < cs[b + 1]; ++m)
            for (int64_t s = 0; s < S; ++s)
                g.data<int64_t>()[m * S + s] =
                    q.empty.data<uint8_t>()[m] ? -1 : ps[b] + int64_t(q.idx.data<int32_t>()[m * S + s]);
    return g;
}

}  // namespace lsf::point
