// Seeded, portable random numbers for the whole engine (init, shuffling, sampling, dropout seeds).
// xoshiro256** 1.0 (Blackman & Vigna 2018, prng.di.unimi.it) seeded through SplitMix64; every
// distribution is written out here because std:: distributions differ between standard libraries:
// uniform = top 53 (f64) or 24 (f32) bits, integer = Lemire's unbiased multiply-shift, normal =
// Box-Muller with no cached second value (the state is exactly four words), shuffle = Fisher-Yates.
// State save/restore (RngState) goes into checkpoints (nn/checkpoint.h).
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace lsf {

using RngState = std::array<uint64_t, 4>;

class Rng {
public:
    explicit Rng(uint64_t seed = 0);
    // An independent stream derived from (seed, stream): per worker, per epoch, per sample.
    static Rng from_stream(uint64_t seed, uint64_t stream);

    uint64_t next_u64();
    uint32_t next_u32() { return uint32_t(next_u64() >> 32); }
    double uniform();                         // [0, 1), 53 random bits
    double uniform(double lo, double hi);     // [lo, hi)
    float uniform_f32();                      // [0, 1), 24 random bits
    int64_t integer(int64_t lo, int64_t hi);  // uniform in [lo, hi] inclusive, unbiased
    uint64_t below(uint64_t n);               // uniform in [0, n), n > 0, unbiased
    double normal();                          // standard normal (Box-Muller)
    double normal(double mean, double std) { return mean + std * normal(); }
    bool bernoulli(double p) { return uniform() < p; }
    template <class T> void shuffle(std::vector<T>& v);
    std::vector<int64_t> permutation(int64_t n);  // a shuffled 0..n-1

    RngState state() const { return s_; }
    void set_state(const RngState& s);  // rejects the all-zero state (xoshiro's only bad state)

private:
    RngState s_;
};

// SplitMix64 step (also the seeding function): public so tests can check it against the paper.
uint64_t splitmix64_next(uint64_t& x);

template <class T> void Rng::shuffle(std::vector<T>& v) {
    for (size_t i = v.size(); i > 1; --i) {
        size_t j = size_t(below(uint64_t(i)));
        std::swap(v[i - 1], v[j]);
    }
}

}  // namespace lsf
