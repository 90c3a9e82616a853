// xoshiro256** and the distributions over it (see rng.h). Reference: the authors' C code at
// prng.di.unimi.it/xoshiro256starstar.c and splitmix64.c; tests/nn/test_rng.cpp pins first values.
#include "lib/core/rng.h"

#include <cmath>

#include "lib/core/check.h"

namespace lsf {
namespace {
inline uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
}  // namespace

uint64_t splitmix64_next(uint64_t& x) {
    uint64_t z = (x += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

Rng::Rng(uint64_t seed) {
    uint64_t x = seed;
    for (auto& w : s_) w = splitmix64_next(x);  // never all zero: splitmix64 is a bijection of a counter
}

Rng Rng::from_stream(uint64_t seed, uint64_t stream) {
    uint64_t x = stream ^ 0xD1B54A32D192ED03ull;
    return Rng(seed ^ splitmix64_next(x));
}

uint64_t Rng::next_u64() {
    const uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
}

double Rng::uniform() { return double(next_u64() >> 11) * 0x1.0p-53; }
double Rng::uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
float Rng::uniform_f32() { return float(next_u64() >> 40) * 0x1.0p-24f; }

uint64_t Rng::below(uint64_t n) {
    LSF_CHECK(n > 0, "Rng::below(0)");
    // Lemire (2019), "Fast random integer generation in an interval": reject the biased low part.
    __uint128_t m = __uint128_t(next_u64()) * n;
    uint64_t low = uint64_t(m);
    if (low < n) {
        const uint64_t threshold = (0 - n) % n;
        while (low < threshold) {
            m = __uint128_t(next_u64()) * n;
            low = uint64_t(m);
        }
    }
    return uint64_t(m >> 64);
}

int64_t Rng::integer(int64_t lo, int64_t hi) {
    LSF_CHECK(lo <= hi, "Rng::integer: empty range [%lld, %lld]", (long long)lo, (long long)hi);
    const uint64_t span = uint64_t(hi) - uint64_t(lo) + 1;  // 0 means the full 64-bit range
    return int64_t(uint64_t(lo) + (span == 0 ? next_u64() : below(span)));
}

double Rng::normal() {
    const double u1 = 1.0 - uniform();  // (0, 1]: log is finite
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586476925 * u2);
}

std::vector<int64_t> Rng::permutation(int64_t n) {
    std::vector<int64_t> p(size_t(n > 0 ? n : 0));
    for (size_t i = 0; i < p.size(); ++i) p[i] = int64_t(i);
    shuffle(p);
    return p;
}

void Rng::set_state(const RngState& s) {
    LSF_CHECK(s[0] | s[1] | s[2] | s[3], "Rng::set_state: the all-zero state is invalid for xoshiro256**");
    s_ = s;
}

}  // namespace lsf
