// Coordinate hashing for the sparse engine (docs/performance.md): an open-addressing, linear-probing table
// on packed 64-bit keys, built in parallel with compare-and-swap on the key slots. Lookups return
// the same value whatever the thread count (keys are unique; only slot positions may differ).
// A coordinate (b, z, y, x) packs to the linear key ((b*D + z)*H + y)*W + x, which is also the
// row-major order of spconv's dense grid, so sorting keys sorts voxels by (b, z, y, x).
#pragma once
#include <cstdint>
#include <vector>

namespace lsf::sparse {

// (D, H, W) of a sparse grid plus the batch size: the key space of a level.
struct GridShape {
    int32_t batch = 1, d = 1, h = 1, w = 1;
    int64_t key(int32_t b, int32_t z, int32_t y, int32_t x) const {
        return ((int64_t(b) * d + z) * h + y) * int64_t(w) + x;
    }
    bool contains(int32_t b, int32_t z, int32_t y, int32_t x) const {
        return b >= 0 && b < batch && z >= 0 && z < d && y >= 0 && y < h && x >= 0 && x < w;
    }
    void decode(int64_t key, int32_t* bzyx) const;  // inverse of key()
};

class CoordHash {
public:
    static constexpr int64_t kEmpty = -1;

    // Room for n keys at load factor <= 1/2 (capacity a power of two).
    explicit CoordHash(int64_t n = 0) { reset(n); }
    void reset(int64_t n);

    // Insert keys[i] -> i for all i, in parallel. Returns the index of a duplicated key or -1.
    int64_t build(const int64_t* keys, int64_t n);
    // Insert-if-absent (thread-safe): returns the slot holding key (value is left untouched).
    int64_t insert_slot(int64_t key);

    int32_t find(int64_t key) const {  // value, or -1 when absent
        uint64_t s = slot_of(key);
        for (;;) {
            int64_t k = keys_[s];
            if (k == key) return vals_[s];
            if (k == kEmpty) return -1;
            s = (s + 1) & mask_;
        }
    }
    int64_t capacity() const { return int64_t(keys_.size()); }
    int64_t slot_key(int64_t s) const { return keys_[s]; }
    int32_t slot_value(int64_t s) const { return vals_[s]; }
    void set_slot_value(int64_t s, int32_t v) { vals_[s] = v; }

private:
    uint64_t slot_of(int64_t key) const {
        return (uint64_t(key) * 0x9E3779B97F4A7C15ull) >> shift_;
    }
    std::vector<int64_t> keys_;
    std::vector<int32_t> vals_;
    uint64_t mask_ = 0;
    int shift_ = 63;
};

// Sort 64-bit non-negative keys ascending, carrying a 32-bit payload (LSD radix sort, <= 11-bit
// digits, only as many passes as max_key needs). Stable; parallel over fixed chunks, so the
// result does not depend on the thread count.
void radix_sort_keys(std::vector<int64_t>& keys, std::vector<int32_t>& payload, int64_t max_key);

}  // namespace lsf::sparse
