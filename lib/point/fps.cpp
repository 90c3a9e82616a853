// Farthest point sampling: the plain reference (OpenPCDet's CUDA kernel written as one loop, its
// tie rule made explicit) and the fast kernel (SoA copy; an AVX2 pass updates the running minima and
// tracks per lane their maximum and its first index; a second pass only when equal maxima make the
// tie rule matter; OpenMP over frames, or over chunks of one very large frame).
// Both give the same indices bit for bit: the distance expression is the same and the winner is
// defined by a total order (value, tie key), so neither chunking nor the thread count matters.
#include "lib/point/fps.h"

#ifdef _OPENMP
#include <omp.h>
#endif
#if defined(__AVX__)
#include <immintrin.h>
#endif

#include <algorithm>
#include <cmath>
#include <limits>

#include "lib/core/check.h"

namespace lsf::point {
namespace {

constexpr float kInitDist = 1e10f;  // OpenPCDet: temp.fill_(1e10)

// Orders the k with equal distance: smaller key wins. Low 32 bits are k itself.
struct TieKey {
    bool cuda = true;
    int bits = 0;
    uint32_t mask = 0;
    uint64_t operator()(int64_t k) const {
        if (!cuda) return uint64_t(k);
        uint32_t v = uint32_t(k) & mask, r = 0;
        for (int i = 0; i < bits; ++i, v >>= 1) r = (r << 1) | (v & 1u);
        return (uint64_t(r) << 32) | uint64_t(k);
    }
};

TieKey tie_key(FpsTie tie, int64_t n) {
    TieKey t;
    t.cuda = tie == FpsTie::openpcdet_cuda;
    const int64_t T = fps_cuda_block_size(n);
    while ((int64_t(1) << t.bits) < T) ++t.bits;
    t.mask = uint32_t(T - 1);
    return t;
}

// Exactly OpenPCDet's expression; lib/point is built with -ffp-contract=off (no FMA contraction).
inline float dist2(float x1, float y1, float z1, float x2, float y2, float z2) {
    return (x2 - x1) * (x2 - x1) + (y2 - y1) * (y2 - y1) + (z2 - z1) * (z2 - z1);
}

// Picks after the first n repeat the first n (VoxelSetAbstraction with fewer points than keypoints).
void repeat_tail(int64_t* out, int64_t n, int64_t m) {
    for (int64_t j = n; j < m; ++j) out[j] = out[j % n];
}

void check_inputs(const Tensor& xyz, const std::vector<int64_t>& cnt, int64_t npoint) {
    LSF_CHECK(xyz.dim() == 2 && xyz.size(1) == 3 && xyz.dtype() == DType::f32,
              "farthest_point_sample: xyz must be f32 (N, 3), got %s", xyz.str().c_str());
    LSF_CHECK(npoint >= 0, "farthest_point_sample: negative npoint %lld", (long long)npoint);
    int64_t total = 0;
    for (size_t b = 0; b < cnt.size(); ++b) {
        LSF_CHECK(cnt[b] > 0 && cnt[b] < (int64_t(1) << 31), "farthest_point_sample: frame %zu has %lld points", b,
                  (long long)cnt[b]);
        total += cnt[b];
    }
    LSF_CHECK(total == xyz.size(0), "farthest_point_sample: frame counts sum to %lld, xyz has %lld rows",
              (long long)total, (long long)xyz.size(0));
}

void fps_frame_reference(const float* p, int64_t n, int64_t m, const TieKey& key, int64_t* out) {
    std::vector<float> temp(size_t(n), kInitDist);
    const int64_t picks = std::min(n, m);
    int64_t old = 0;
    out[0] = 0;
    for (int64_t j = 1; j < picks; ++j) {
        const float x1 = p[old * 3], y1 = p[old * 3 + 1], z1 = p[old * 3 + 2];
        float best = -1.f;
        int64_t besti = -1;
        for (int64_t k = 0; k < n; ++k) {
            const float d = dist2(x1, y1, z1, p[k * 3], p[k * 3 + 1], p[k * 3 + 2]);
            const float d2 = std::min(d, temp[size_t(k)]);
            temp[size_t(k)] = d2;
            if (d2 > best || (d2 == best && key(k) < key(besti))) {
                best = d2;
                besti = k;
            }
        }
        old = besti;
        out[j] = old;
    }
    repeat_tail(out, n, m);
}

// The largest running minimum of a chunk, the lowest k holding it, and whether no other k holds it.
struct ChunkMax {
    float value = -1.f;
    int64_t first = -1;
    bool unique = false;
};

// temp[k] = min(temp[k], |p_k - c|^2) over [lo, hi), tracking per AVX lane the maximum, its first k
// and whether it was met twice (the lane's k ascend, so "first" is the lane's lowest).
ChunkMax update_chunk(const float* X, const float* Y, const float* Z, float* temp, int64_t lo, int64_t hi, float x1,
                      float y1, float z1) {
    float best = -1.f;
    int64_t first = -1;
    int count = 0;  // elements equal to best, saturating at 2
    int64_t k = lo;
#if defined(__AVX2__)
    const __m256 vx = _mm256_set1_ps(x1), vy = _mm256_set1_ps(y1), vz = _mm256_set1_ps(z1);
    __m256 vmax = _mm256_set1_ps(-1.f), vtie = _mm256_setzero_ps();
    __m256i vidx = _mm256_set1_epi32(-1), kv = _mm256_add_epi32(_mm256_set1_epi32(int32_t(lo)),
                                                                _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
    const __m256i eight = _mm256_set1_epi32(8);
    for (; k + 8 <= hi; k += 8) {
        const __m256 dx = _mm256_sub_ps(_mm256_loadu_ps(X + k), vx);
        const __m256 dy = _mm256_sub_ps(_mm256_loadu_ps(Y + k), vy);
        const __m256 dz = _mm256_sub_ps(_mm256_loadu_ps(Z + k), vz);
        const __m256 d = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)), _mm256_mul_ps(dz, dz));
        const __m256 t = _mm256_min_ps(d, _mm256_loadu_ps(temp + k));
        _mm256_storeu_ps(temp + k, t);
        const __m256 gt = _mm256_cmp_ps(t, vmax, _CMP_GT_OQ), eq = _mm256_cmp_ps(t, vmax, _CMP_EQ_OQ);
        vmax = _mm256_blendv_ps(vmax, t, gt);
        vidx = _mm256_castps_si256(_mm256_blendv_ps(_mm256_castsi256_ps(vidx), _mm256_castsi256_ps(kv), gt));
        vtie = _mm256_or_ps(_mm256_andnot_ps(gt, vtie), eq);
        kv = _mm256_add_epi32(kv, eight);
    }
    alignas(32) float lv[8];
    alignas(32) int32_t li[8];
    _mm256_store_ps(lv, vmax);
    _mm256_store_si256(reinterpret_cast<__m256i*>(li), vidx);
    const int tie_bits = _mm256_movemask_ps(vtie);
    for (int l = 0; l < 8; ++l) {
        if (li[l] < 0) continue;  // lane saw no element
        const int c = (tie_bits >> l) & 1 ? 2 : 1;
        if (lv[l] > best) {
            best = lv[l];
            first = li[l];
            count = c;
        } else if (lv[l] == best) {
            first = std::min<int64_t>(first, li[l]);
            count = 2;
        }
    }
#endif
    for (; k < hi; ++k) {
        const float t = std::min(dist2(x1, y1, z1, X[k], Y[k], Z[k]), temp[k]);
        temp[k] = t;
        if (t > best) {
            best = t;
            first = k;
            count = 1;
        } else if (t == best) {
            count = 2;
        }
    }
    return {best, first, count == 1};
}

// The smallest tie key among k in [lo, hi) with temp[k] == M (UINT64_MAX if none).
uint64_t best_key_in_chunk(const float* temp, int64_t lo, int64_t hi, float M, const TieKey& key) {
    uint64_t best = std::numeric_limits<uint64_t>::max();
    int64_t k = lo;
#if defined(__AVX__)
    const __m256 vm = _mm256_set1_ps(M);
    for (; k + 8 <= hi; k += 8) {
        unsigned mask = unsigned(_mm256_movemask_ps(_mm256_cmp_ps(_mm256_loadu_ps(temp + k), vm, _CMP_EQ_OQ)));
        for (; mask; mask &= mask - 1) {
            best = std::min(best, key(k + __builtin_ctz(mask)));
            if (!key.cuda) return best;
        }
    }
#endif
    for (; k < hi; ++k)
        if (temp[k] == M) {
            best = std::min(best, key(k));
            if (!key.cuda) return best;
        }
    return best;
}

// One frame with `threads` threads splitting the points into chunks (2 barriers per pick).
void fps_frame_fast(const float* p, int64_t n, int64_t m, const TieKey& key, int threads, int64_t* out) {
    const size_t un = static_cast<size_t>(n);
    std::vector<float> X(un), Y(un), Z(un), temp(un, kInitDist);
    for (int64_t k = 0; k < n; ++k) {
        X[size_t(k)] = p[k * 3];
        Y[size_t(k)] = p[k * 3 + 1];
        Z[size_t(k)] = p[k * 3 + 2];
    }
    const int64_t picks = std::min(n, m);
    out[0] = 0;
    std::vector<ChunkMax> tmax(static_cast<size_t>(threads));
    std::vector<uint64_t> tkey(static_cast<size_t>(threads));
#pragma omp parallel num_threads(threads) if (threads > 1)
    {
        int t = 0, nt = 1;
#ifdef _OPENMP
        t = omp_get_thread_num();
        nt = omp_get_num_threads();
#endif
        const int64_t per = ((n + nt - 1) / nt + 7) / 8 * 8;
        const int64_t lo = std::min(n, t * per), hi = std::min(n, lo + per);
        int64_t old = 0;
        for (int64_t j = 1; j < picks; ++j) {
            const ChunkMax cm = update_chunk(X.data(), Y.data(), Z.data(), temp.data(), lo, hi, X[size_t(old)],
                                             Y[size_t(old)], Z[size_t(old)]);
            tmax[size_t(t)] = cm;
#pragma omp barrier
            float M = -1.f;
            for (int i = 0; i < nt; ++i) M = std::max(M, tmax[size_t(i)].value);
            // The chunk's own answer when it is decisive (lowest index, or a unique maximum); else scan it.
            if (cm.value != M || cm.first < 0) tkey[size_t(t)] = std::numeric_limits<uint64_t>::max();
            else if (!key.cuda || cm.unique) tkey[size_t(t)] = key(cm.first);
            else tkey[size_t(t)] = best_key_in_chunk(temp.data(), lo, hi, M, key);
#pragma omp barrier
            uint64_t kb = std::numeric_limits<uint64_t>::max();
            for (int i = 0; i < nt; ++i) kb = std::min(kb, tkey[size_t(i)]);
            old = int64_t(kb & 0xffffffffu);
            if (t == 0) out[j] = old;
        }
    }
    repeat_tail(out, n, m);
}

}  // namespace

int64_t fps_cuda_block_size(int64_t n) {
    const int pow_2 = int(std::log(double(n)) / std::log(2.0));  // opt_n_threads, as written upstream
    return std::max<int64_t>(std::min<int64_t>(int64_t(1) << pow_2, 1024), 1);
}

Tensor farthest_point_sample_reference(const Tensor& xyz, const std::vector<int64_t>& cnt, int64_t npoint,
                                       FpsTie tie) {
    check_inputs(xyz, cnt, npoint);
    Tensor out = Tensor::empty({int64_t(cnt.size()) * npoint}, DType::i64);
    int64_t start = 0;
    for (size_t b = 0; b < cnt.size(); ++b) {
        int64_t* o = out.data<int64_t>() + int64_t(b) * npoint;
        if (npoint > 0) fps_frame_reference(xyz.data<float>() + start * 3, cnt[b], npoint, tie_key(tie, cnt[b]), o);
        for (int64_t j = 0; j < npoint; ++j) o[j] += start;
        start += cnt[b];
    }
    return out;
}

Tensor farthest_point_sample(const Tensor& xyz, const std::vector<int64_t>& cnt, int64_t npoint, FpsTie tie,
                             int64_t min_points_per_thread) {
    LSF_CHECK(min_points_per_thread > 0, "farthest_point_sample: min_points_per_thread must be positive");
    check_inputs(xyz, cnt, npoint);
    const int64_t B = int64_t(cnt.size());
    Tensor out = Tensor::empty({B * npoint}, DType::i64);
    if (npoint == 0 || B == 0) return out;
    std::vector<int64_t> start(size_t(B) + 1, 0);
    for (int64_t b = 0; b < B; ++b) start[size_t(b) + 1] = start[size_t(b)] + cnt[size_t(b)];
    int max_threads = 1;
#ifdef _OPENMP
    max_threads = omp_get_max_threads();
#endif
    auto frame = [&](int64_t b, int threads) {
        int64_t* o = out.data<int64_t>() + b * npoint;
        const int64_t n = cnt[size_t(b)];
        fps_frame_fast(xyz.data<float>() + start[size_t(b)] * 3, n, npoint, tie_key(tie, n), threads, o);
        for (int64_t j = 0; j < npoint; ++j) o[j] += start[size_t(b)];
    };
    if (B >= 2 && max_threads > 1) {
#pragma omp parallel for schedule(dynamic, 1)
        for (int64_t b = 0; b < B; ++b) frame(b, 1);
    } else {
        for (int64_t b = 0; b < B; ++b)
            frame(b, int(std::max<int64_t>(1, std::min<int64_t>(max_threads, cnt[size_t(b)] / min_points_per_thread))));
    }
    return out;
}

}  // namespace lsf::point
