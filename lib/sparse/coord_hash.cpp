// Open-addressing coordinate hash (see coord_hash.h) and the radix sort used to order new sites.
#include "lib/sparse/coord_hash.h"

#include <algorithm>

#include "lib/core/check.h"

namespace lsf::sparse {

void GridShape::decode(int64_t key, int32_t* bzyx) const {
    bzyx[3] = int32_t(key % w);
    key /= w;
    bzyx[2] = int32_t(key % h);
    key /= h;
    bzyx[1] = int32_t(key % d);
    bzyx[0] = int32_t(key / d);
}

void CoordHash::reset(int64_t n) {
    int64_t cap = 16;
    int bits = 4;
    while (cap < 2 * n) {
        cap *= 2;
        ++bits;
    }
    keys_.assign(size_t(cap), kEmpty);
    vals_.assign(size_t(cap), -1);
    mask_ = uint64_t(cap - 1);
    shift_ = 64 - bits;
}

int64_t CoordHash::insert_slot(int64_t key) {
    uint64_t s = slot_of(key);
    for (;;) {
        int64_t k = __atomic_load_n(&keys_[s], __ATOMIC_RELAXED);
        if (k == key) return int64_t(s);
        if (k == kEmpty) {
            int64_t expected = kEmpty;
            if (__atomic_compare_exchange_n(&keys_[s], &expected, key, false, __ATOMIC_ACQ_REL,
                                            __ATOMIC_RELAXED))
                return int64_t(s);
            if (expected == key) return int64_t(s);  // another thread inserted the same key
        }
        s = (s + 1) & mask_;
    }
}

int64_t CoordHash::build(const int64_t* keys, int64_t n) {
    LSF_CHECK(2 * n <= capacity(), "CoordHash: %lld keys do not fit capacity %lld", (long long)n,
              (long long)capacity());
    int64_t dup = -1;
#pragma omp parallel for schedule(static) if (n > 4096)
    for (int64_t i = 0; i < n; ++i) {
        uint64_t s = slot_of(keys[i]);
        for (;;) {
            int64_t expected = kEmpty;
            if (__atomic_compare_exchange_n(&keys_[s], &expected, keys[i], false, __ATOMIC_ACQ_REL,
                                            __ATOMIC_RELAXED)) {
                vals_[s] = int32_t(i);
                break;
            }
            if (expected == keys[i]) {
#pragma omp critical(lsf_coord_hash_dup)
                dup = dup < 0 ? i : std::min(dup, i);
                break;
            }
            s = (s + 1) & mask_;
        }
    }
    return dup;
}

void radix_sort_keys(std::vector<int64_t>& keys, std::vector<int32_t>& payload, int64_t max_key) {
    const int64_t n = int64_t(keys.size());
    LSF_CHECK(int64_t(payload.size()) == n, "radix_sort_keys: %lld keys, %zu payloads", (long long)n, payload.size());
    int bits = 0;
    while (bits < 63 && (int64_t(1) << bits) <= max_key) ++bits;
    const int passes = (bits + 10) / 11, width = passes ? (bits + passes - 1) / passes : 0;
    const int64_t B = int64_t(1) << width;
    // Fixed chunking (not the thread count) so the result is the same for any number of threads.
    const int64_t n_chunks = std::max<int64_t>(1, std::min<int64_t>(16, n / 8192));
    const int64_t per = (n + n_chunks - 1) / std::max<int64_t>(n_chunks, 1);
    std::vector<int64_t> k2(static_cast<size_t>(n)), off(static_cast<size_t>(n_chunks * B));
    std::vector<int32_t> p2(static_cast<size_t>(n));
    for (int pass = 0, shift = 0; pass < passes; ++pass, shift += width) {
        std::fill(off.begin(), off.end(), 0);
#pragma omp parallel for schedule(static) if (n_chunks > 1)
        for (int64_t c = 0; c < n_chunks; ++c)
            for (int64_t i = c * per; i < std::min(n, (c + 1) * per); ++i)
                ++off[size_t(c * B + ((keys[size_t(i)] >> shift) & (B - 1)))];
        int64_t run = 0;
        for (int64_t d = 0; d < B; ++d)
            for (int64_t c = 0; c < n_chunks; ++c) {
                const int64_t v = off[size_t(c * B + d)];
                off[size_t(c * B + d)] = run;
                run += v;
            }
#pragma omp parallel for schedule(static) if (n_chunks > 1)
        for (int64_t c = 0; c < n_chunks; ++c) {
            int64_t* o = &off[size_t(c * B)];
            for (int64_t i = c * per; i < std::min(n, (c + 1) * per); ++i) {
                const int64_t dst = o[(keys[size_t(i)] >> shift) & (B - 1)]++;
                k2[size_t(dst)] = keys[size_t(i)];
                p2[size_t(dst)] = payload[size_t(i)];
            }
        }
        keys.swap(k2);
        payload.swap(p2);
    }
}

}  // namespace lsf::sparse
