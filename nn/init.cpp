// Initialisers (see init.h): each writes the tensor in place, f32 or f64, no autograd history.
#include "nn/init.h"

#include <cmath>

#include "lib/ops/dispatch.h"

namespace lsf::nn {
namespace {
template <class F> void fill_with(Tensor& t, F draw) {
    LSF_DISPATCH_FLOAT(t.dtype(), T, {
        T* p = t.data<T>();
        for (int64_t i = 0; i < t.numel(); ++i) p[i] = T(draw());
    });
}
}  // namespace

std::pair<int64_t, int64_t> fan_in_and_fan_out(const Tensor& w) {
    LSF_CHECK(w.dim() >= 2, "fan in/out need a weight with at least 2 dims, got %s", w.str().c_str());
    int64_t receptive = 1;
    for (int64_t d = 2; d < w.dim(); ++d) receptive *= w.size(d);
    return {w.size(1) * receptive, w.size(0) * receptive};
}

void uniform_(Tensor& t, double lo, double hi, Rng& rng) {
    fill_with(t, [&] { return rng.uniform(lo, hi); });
}

void normal_(Tensor& t, double mean, double std, Rng& rng) {
    fill_with(t, [&] { return rng.normal(mean, std); });
}

void constant_(Tensor& t, double value) { t.fill(value); }

void kaiming_uniform_(Tensor& w, double a, Rng& rng) {
    const double gain = std::sqrt(2.0 / (1.0 + a * a));
    const double bound = gain * std::sqrt(3.0 / double(fan_in_and_fan_out(w).first));
    uniform_(w, -bound, bound, rng);
}

void kaiming_normal_(Tensor& w, double a, Rng& rng) {
    const double gain = std::sqrt(2.0 / (1.0 + a * a));
    normal_(w, 0.0, gain / std::sqrt(double(fan_in_and_fan_out(w).first)), rng);
}

void xavier_uniform_(Tensor& w, double gain, Rng& rng) {
    auto [fi, fo] = fan_in_and_fan_out(w);
    const double bound = gain * std::sqrt(6.0 / double(fi + fo));
    uniform_(w, -bound, bound, rng);
}

void xavier_normal_(Tensor& w, double gain, Rng& rng) {
    auto [fi, fo] = fan_in_and_fan_out(w);
    normal_(w, 0.0, gain * std::sqrt(2.0 / double(fi + fo)), rng);
}

}  // namespace lsf::nn
