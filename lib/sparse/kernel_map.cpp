// Kernel-map builders (see kernel_map.h): parallel hash build, per-offset neighbour queries, then a
// counting pass over fixed row chunks and a prefix sum so that every thread writes its own pairs
// and the result does not depend on the thread count.
#include "lib/sparse/kernel_map.h"

#include <algorithm>
#include <map>

#include "lib/core/check.h"
#include "lib/core/clock.h"

namespace lsf::sparse {
namespace {

constexpr int64_t kChunk = 1024;  // rows per counting chunk (fixed: independent of threads)

// Kernel offset k -> (kz, ky, kx).
Int3 offset_of(int k, const Int3& ks) { return {k / (ks[1] * ks[2]), (k / ks[2]) % ks[1], k % ks[2]}; }

std::vector<int64_t> coords_to_keys(const int32_t* c, int64_t n, const GridShape& s) {
    std::vector<int64_t> keys(static_cast<size_t>(n));
    int64_t bad = n;
#pragma omp parallel for schedule(static) reduction(min : bad) if (n > 8192)
    for (int64_t i = 0; i < n; ++i) {
        const int32_t* p = c + 4 * i;
        if (!s.contains(p[0], p[1], p[2], p[3])) bad = std::min(bad, i);
        keys[size_t(i)] = s.key(p[0], p[1], p[2], p[3]);
    }
    if (bad < n) {
        const int32_t* p = c + 4 * bad;
        LSF_FAIL("sparse coordinates: row %lld (b=%d, z=%d, y=%d, x=%d) is outside batch %d x grid (%d, %d, %d)",
                 (long long)bad, p[0], p[1], p[2], p[3], s.batch, s.d, s.h, s.w);
    }
    return keys;
}

void build_unique(CoordHash& hash, const std::vector<int64_t>& keys, const int32_t* c) {
    int64_t n = int64_t(keys.size());
    hash.reset(n);
    int64_t dup = hash.build(keys.data(), n);
    if (dup >= 0) {
        const int32_t* p = c + 4 * dup;
        LSF_FAIL("sparse coordinates: row %lld (b=%d, z=%d, y=%d, x=%d) duplicates an earlier row "
                 "(merge duplicates before building a sparse tensor, e.g. by voxelising)",
                 (long long)dup, p[0], p[1], p[2], p[3]);
    }
}

// Turn per-chunk counts (n_chunks x K) into start[] and per-chunk write positions (in place).
void prefix_counts(std::vector<int64_t>& cnt, int64_t n_chunks, int K, std::vector<int64_t>& start) {
    start.assign(size_t(K) + 1, 0);
    for (int k = 0; k < K; ++k) {
        int64_t s = start[size_t(k)];
        for (int64_t c = 0; c < n_chunks; ++c) {
            int64_t v = cnt[size_t(c * K + k)];
            cnt[size_t(c * K + k)] = s;
            s += v;
        }
        start[size_t(k) + 1] = s;
    }
}

// SubM pairs from the half neighbour table nbr (n x K/2, entry p for row order[p], or row p when
// order is null): offset k gets (nbr, i), its mirror K-1-k gets (i, nbr); counted per fixed
// chunk so every thread writes its own slots. Pairs follow p, i.e. spatial order when sorted.
void subm_pairs_from_neighbours(const std::vector<int32_t>& nbr, const int32_t* order, int64_t n, int K,
                                KernelMap* mp) {
    KernelMap& m = *mp;
    const int half = K / 2;
    const int64_t n_chunks = (n + kChunk - 1) / kChunk;
    std::vector<int64_t> cnt(static_cast<size_t>(n_chunks) * K, 0);
#pragma omp parallel for schedule(static)
    for (int64_t c = 0; c < n_chunks; ++c) {
        for (int64_t i = c * kChunk; i < std::min(n, (c + 1) * kChunk); ++i)
            for (int k = 0; k < half; ++k) cnt[size_t(c * K + k)] += nbr[size_t(i * half + k)] >= 0;
        for (int k = 0; k < half; ++k) cnt[size_t(c * K + K - 1 - k)] = cnt[size_t(c * K + k)];
    }
    prefix_counts(cnt, n_chunks, K, m.start);
    m.in.resize(size_t(m.start.back()));
    m.out.resize(size_t(m.start.back()));
#pragma omp parallel for schedule(static)
    for (int64_t c = 0; c < n_chunks; ++c) {
        int64_t* pos = &cnt[size_t(c * K)];
        for (int64_t i = c * kChunk; i < std::min(n, (c + 1) * kChunk); ++i) {
            for (int k = 0; k < half; ++k) {
                const int32_t j = nbr[size_t(i * half + k)], row = order ? order[i] : int32_t(i);
                if (j < 0) continue;
                int64_t a = pos[k]++, b = pos[K - 1 - k]++;
                m.in[size_t(a)] = j;     // offset k: out row reads in j
                m.out[size_t(a)] = row;
                m.in[size_t(b)] = row;   // mirrored offset: out j reads in row
                m.out[size_t(b)] = j;
            }
        }
    }
}

// Strided-conv candidates (output key, input row * K + offset) for every input, generated per axis
// (o = (p + pad - k) / s where integral and inside the output grid), in input-row order.
void conv_candidates(const int32_t* coords, int64_t n, const GridShape& os, const ConvGeometry& g,
                     std::vector<int64_t>* key_out, std::vector<int32_t>* pay_out) {
    const int K = g.volume();
    const int64_t n_chunks = (n + kChunk - 1) / kChunk;
    auto for_candidates = [&](int64_t i, auto&& emit) {
        const int32_t* p = coords + 4 * i;
        int32_t ko[3][8], oo[3][8], cnt_a[3] = {0, 0, 0};
        const int32_t od[3] = {os.d, os.h, os.w};
        for (int a = 0; a < 3; ++a)
            for (int k = 0; k < g.ksize[a] && cnt_a[a] < 8; ++k) {
                const int32_t t = p[1 + a] + g.pad[a] - k;
                if (t < 0 || t % g.stride[a] || t / g.stride[a] >= od[a]) continue;
                ko[a][cnt_a[a]] = k;
                oo[a][cnt_a[a]++] = t / g.stride[a];
            }
        for (int u = 0; u < cnt_a[0]; ++u)
            for (int v = 0; v < cnt_a[1]; ++v)
                for (int w = 0; w < cnt_a[2]; ++w)
                    emit(os.key(p[0], oo[0][u], oo[1][v], oo[2][w]),
                         (ko[0][u] * g.ksize[1] + ko[1][v]) * g.ksize[2] + ko[2][w]);
    };
    for (int a = 0; a < 3; ++a) LSF_CHECK(g.ksize[a] <= 8 * g.stride[a], "conv kernel %d too large", g.ksize[a]);
    std::vector<int64_t> ccount(size_t(n_chunks) + 1, 0);
#pragma omp parallel for schedule(static)
    for (int64_t c = 0; c < n_chunks; ++c)
        for (int64_t i = c * kChunk; i < std::min(n, (c + 1) * kChunk); ++i)
            for_candidates(i, [&](int64_t, int) { ++ccount[size_t(c) + 1]; });
    for (int64_t c = 0; c < n_chunks; ++c) ccount[size_t(c) + 1] += ccount[size_t(c)];
    const int64_t n_cand = ccount[size_t(n_chunks)];
    std::vector<int64_t>& key = *key_out;
    std::vector<int32_t>& pay = *pay_out;
    key.resize(size_t(n_cand));
    pay.resize(size_t(n_cand));
#pragma omp parallel for schedule(static)
    for (int64_t c = 0; c < n_chunks; ++c) {
        int64_t w = ccount[size_t(c)];
        for (int64_t i = c * kChunk; i < std::min(n, (c + 1) * kChunk); ++i)
            for_candidates(i, [&](int64_t kk, int k) {
                key[size_t(w)] = kk;
                pay[size_t(w++)] = int32_t(i * K + k);
            });
    }
}

}  // namespace

GridShape conv_output_shape(const GridShape& in, const ConvGeometry& g) {
    GridShape o = in;
    int32_t* dims[3] = {&o.d, &o.h, &o.w};
    const int32_t ins[3] = {in.d, in.h, in.w};
    for (int a = 0; a < 3; ++a) {
        LSF_CHECK(g.ksize[a] >= 1 && g.stride[a] >= 1 && g.pad[a] >= 0, "conv geometry: bad k/s/p on axis %d", a);
        *dims[a] = (ins[a] + 2 * g.pad[a] - g.ksize[a]) / g.stride[a] + 1;
        LSF_CHECK(*dims[a] >= 1, "conv geometry: output size %d on axis %d (input %d, k %d, s %d, p %d)", *dims[a],
                  a, ins[a], g.ksize[a], g.stride[a], g.pad[a]);
    }
    return o;
}

int64_t KernelMap::total_pairs() const {
    int64_t t = start.empty() ? 0 : start.back();
    return identity_offset >= 0 ? t + n_in : t;
}

KernelMap KernelMap::transposed() const {
    KernelMap t = *this;
    t.in.swap(t.out);
    std::swap(t.n_in, t.n_out);
    return t;
}

void check_coords(const int32_t* coords, int64_t n, const GridShape& shape) {
    std::vector<int64_t> keys = coords_to_keys(coords, n, shape);
    CoordHash h;
    build_unique(h, keys, coords);
}

KernelMap kernel_map_subm(const int32_t* coords, int64_t n, const GridShape& s, const Int3& ks, MapTiming* tm) {
    for (int a = 0; a < 3; ++a) LSF_CHECK(ks[a] % 2 == 1, "SubM kernel size must be odd, got %d on axis %d", ks[a], a);
    double t0 = now_s();
    const int K = ks[0] * ks[1] * ks[2], half = K / 2;
    KernelMap m;
    m.kernel_volume = K;
    m.n_in = m.n_out = n;
    m.identity_offset = half;
    // Sorted keys (Minuet): for a fixed offset the neighbour key is key + delta, so queries taken in
    // key order are themselves sorted and one forward-moving pointer answers them (no hash probes).
    std::vector<int64_t> sk = coords_to_keys(coords, n, s);
    std::vector<int32_t> sr(static_cast<size_t>(n));
    for (int64_t i = 0; i < n; ++i) sr[size_t(i)] = int32_t(i);
    radix_sort_keys(sk, sr, s.key(s.batch - 1, s.d - 1, s.h - 1, s.w - 1));
    for (int64_t i = 1; i < n; ++i)
        if (sk[size_t(i)] == sk[size_t(i - 1)]) {
            const int64_t r = std::max(sr[size_t(i)], sr[size_t(i - 1)]), q = std::min(sr[size_t(i)], sr[size_t(i - 1)]);
            const int32_t* p = coords + 4 * r;
            LSF_FAIL("sparse coordinates: row %lld (b=%d, z=%d, y=%d, x=%d) duplicates row %lld (merge duplicates "
                     "before building a sparse tensor, e.g. by voxelising)", (long long)r, p[0], p[1], p[2], p[3],
                     (long long)q);
        }
    double t1 = now_s();
    // nbr[p*half + k] = row at (coords of sorted position p) + d_k, for the first half of the offsets.
    std::vector<int32_t> nbr(static_cast<size_t>(n) * half), sc(static_cast<size_t>(n) * 4);
#pragma omp parallel for schedule(static) if (n > 8192)
    for (int64_t p = 0; p < n; ++p)
        for (int a = 0; a < 4; ++a) sc[size_t(4 * p + a)] = coords[4 * int64_t(sr[size_t(p)]) + a];
    const int64_t n_chunks = (n + kChunk - 1) / kChunk;
#pragma omp parallel for schedule(static) collapse(2)
    for (int64_t c = 0; c < n_chunks; ++c)
        for (int k = 0; k < half; ++k) {
            const Int3 o = offset_of(k, ks);
            const int32_t dz = o[0] - ks[0] / 2, dy = o[1] - ks[1] / 2, dx = o[2] - ks[2] / 2;
            const int64_t delta = (int64_t(dz) * s.h + dy) * int64_t(s.w) + dx;
            const int64_t p0 = c * kChunk, p1 = std::min(n, p0 + kChunk);
            int64_t q = std::lower_bound(sk.begin(), sk.end(), sk[size_t(p0)] + delta) - sk.begin();
            for (int64_t p = p0; p < p1; ++p) {
                const int32_t* cr = &sc[size_t(4 * p)];
                int32_t j = -1;
                if (s.contains(cr[0], cr[1] + dz, cr[2] + dy, cr[3] + dx)) {
                    const int64_t t = sk[size_t(p)] + delta;
                    while (q < n && sk[size_t(q)] < t) ++q;
                    if (q < n && sk[size_t(q)] == t) j = sr[size_t(q)];
                }
                nbr[size_t(p) * half + k] = j;
            }
        }
    double t2 = now_s();
    subm_pairs_from_neighbours(nbr, sr.data(), n, K, &m);
    if (tm) *tm = {t1 - t0, t2 - t1, now_s() - t2};
    return m;
}

KernelMap kernel_map_subm_hash(const int32_t* coords, int64_t n, const GridShape& s, const Int3& ks) {
    for (int a = 0; a < 3; ++a) LSF_CHECK(ks[a] % 2 == 1, "SubM kernel size must be odd, got %d on axis %d", ks[a], a);
    const int K = ks[0] * ks[1] * ks[2], half = K / 2;
    KernelMap m;
    m.kernel_volume = K;
    m.n_in = m.n_out = n;
    m.identity_offset = half;
    CoordHash hash;
    build_unique(hash, coords_to_keys(coords, n, s), coords);
    std::vector<int32_t> nbr(static_cast<size_t>(n) * half);
#pragma omp parallel for schedule(static)
    for (int64_t i = 0; i < n; ++i) {
        const int32_t* p = coords + 4 * i;
        for (int k = 0; k < half; ++k) {
            const Int3 o = offset_of(k, ks);
            const int32_t z = p[1] + o[0] - ks[0] / 2, y = p[2] + o[1] - ks[1] / 2, x = p[3] + o[2] - ks[2] / 2;
            nbr[size_t(i * half + k)] = s.contains(p[0], z, y, x) ? hash.find(s.key(p[0], z, y, x)) : -1;
        }
    }
    subm_pairs_from_neighbours(nbr, nullptr, n, K, &m);
    return m;
}

KernelMap kernel_map_conv(const int32_t* coords, int64_t n, const GridShape& s, const ConvGeometry& g,
                          std::vector<int32_t>* out_coords, MapTiming* tm) {
    double t0 = now_s();
    const GridShape os = conv_output_shape(s, g);
    const int K = g.volume();
    coords_to_keys(coords, n, s);  // range check (uniqueness is checked where tensors are created)
    LSF_CHECK(n * K < (int64_t(1) << 31), "kernel_map_conv: %lld inputs x %d offsets exceed int32 pair ids",
              (long long)n, K);
    std::vector<int64_t> key;
    std::vector<int32_t> pay;
    conv_candidates(coords, n, os, g, &key, &pay);
    const int64_t n_cand = int64_t(key.size());
    double t1 = now_s();
    radix_sort_keys(key, pay, os.key(os.batch - 1, os.d - 1, os.h - 1, os.w - 1));
    // Output rows = distinct keys in order; pairs grouped by offset (stable: ordered by output row).
    KernelMap m;
    m.kernel_volume = K;
    m.n_in = n;
    m.start.assign(size_t(K) + 1, 0);
    std::vector<int32_t> orow(static_cast<size_t>(n_cand));
    int64_t u = -1;
    out_coords->clear();
    for (int64_t j = 0; j < n_cand; ++j) {
        if (j == 0 || key[size_t(j)] != key[size_t(j - 1)]) {
            ++u;
            int32_t c4[4];
            os.decode(key[size_t(j)], c4);
            out_coords->insert(out_coords->end(), c4, c4 + 4);
        }
        orow[size_t(j)] = int32_t(u);
        ++m.start[size_t(pay[size_t(j)] % K) + 1];
    }
    m.n_out = u + 1;
    double t2 = now_s();
    for (int k = 0; k < K; ++k) m.start[size_t(k) + 1] += m.start[size_t(k)];
    m.in.resize(size_t(n_cand));
    m.out.resize(size_t(n_cand));
    std::vector<int64_t> pos(m.start.begin(), m.start.end() - 1);
    for (int64_t j = 0; j < n_cand; ++j) {
        const int64_t at = pos[size_t(pay[size_t(j)] % K)]++;
        m.in[size_t(at)] = pay[size_t(j)] / K;
        m.out[size_t(at)] = orow[size_t(j)];
    }
    if (tm) *tm = {t1 - t0, t2 - t1, now_s() - t2};
    return m;
}

// ---------------- reference builders (serial, std::map) ----------------

KernelMap kernel_map_subm_ref(const int32_t* coords, int64_t n, const GridShape& s, const Int3& ks) {
    const int K = ks[0] * ks[1] * ks[2];
    std::map<int64_t, int32_t> index;
    for (int64_t i = 0; i < n; ++i) {
        const int32_t* p = coords + 4 * i;
        LSF_CHECK(s.contains(p[0], p[1], p[2], p[3]), "row %lld outside the grid", (long long)i);
        LSF_CHECK(index.emplace(s.key(p[0], p[1], p[2], p[3]), int32_t(i)).second, "row %lld duplicated",
                  (long long)i);
    }
    KernelMap m;
    m.kernel_volume = K;
    m.n_in = m.n_out = n;
    m.identity_offset = K / 2;
    m.start.assign(size_t(K) + 1, 0);
    for (int k = 0; k < K; ++k) {
        Int3 o = offset_of(k, ks);
        for (int64_t i = 0; k != K / 2 && i < n; ++i) {  // output i reads input at i + d_k
            const int32_t* p = coords + 4 * i;
            int32_t z = p[1] + o[0] - ks[0] / 2, y = p[2] + o[1] - ks[1] / 2, x = p[3] + o[2] - ks[2] / 2;
            if (!s.contains(p[0], z, y, x)) continue;
            auto it = index.find(s.key(p[0], z, y, x));
            if (it == index.end()) continue;
            m.in.push_back(it->second);
            m.out.push_back(int32_t(i));
        }
        m.start[size_t(k) + 1] = int64_t(m.in.size());
    }
    return m;
}

KernelMap kernel_map_conv_ref(const int32_t* coords, int64_t n, const GridShape& s, const ConvGeometry& g,
                              std::vector<int32_t>* out_coords) {
    const GridShape os = conv_output_shape(s, g);
    const int K = g.volume();
    std::map<int64_t, int32_t> outs;  // output key -> row, rows assigned in key order below
    auto out_key = [&](const int32_t* p, int k, int64_t* key) {
        Int3 o = offset_of(k, g.ksize);
        int32_t q[3];
        for (int a = 0; a < 3; ++a) {
            int32_t t = p[1 + a] + g.pad[a] - o[a];
            if (t < 0 || t % g.stride[a]) return false;
            q[a] = t / g.stride[a];
        }
        if (!os.contains(p[0], q[0], q[1], q[2])) return false;
        *key = os.key(p[0], q[0], q[1], q[2]);
        return true;
    };
    int64_t key;
    for (int64_t i = 0; i < n; ++i)
        for (int k = 0; k < K; ++k)
            if (out_key(coords + 4 * i, k, &key)) outs[key] = 0;
    int32_t row = 0;
    out_coords->clear();
    for (auto& [kk, r] : outs) {
        r = row++;
        int32_t c[4];
        os.decode(kk, c);
        out_coords->insert(out_coords->end(), c, c + 4);
    }
    KernelMap m;
    m.kernel_volume = K;
    m.n_in = n;
    m.n_out = row;
    m.start.assign(size_t(K) + 1, 0);
    for (int k = 0; k < K; ++k) {
        for (int64_t i = 0; i < n; ++i)
            if (out_key(coords + 4 * i, k, &key)) {
                m.in.push_back(int32_t(i));
                m.out.push_back(outs[key]);
            }
        m.start[size_t(k) + 1] = int64_t(m.in.size());
    }
    return m;
}

}  // namespace lsf::sparse
