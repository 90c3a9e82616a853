// train_precision_ab: see train_precision.h.
#include "apps/bench/train_precision.h"

#include <cstdio>

#include "apps/bench/scaling.h"
#include "lib/autograd/autograd.h"
#include "lib/core/clock.h"
#include "lib/core/check.h"
#include "nn/fused/fused_sequential.h"

namespace lsf::bench {
namespace {

const char* kParts[] = {"step (forward + loss + backward)", "forward + loss", "backward", "BEV backbone forward",
                        "BEV blocks backward (chain)"};
constexpr int kNumParts = 5;

// One training step; the seconds of each part.
std::vector<double> one_step(det::Detector3D& model, const det::Batch& batch) {
    model.module().zero_grad();
    det::StageTimer st;
    BackwardProfile prof;
    const double t0 = now_s();
    const det::LossTerms l = model.training_loss(batch, &st);
    const double t1 = now_s();
    backward(l.total);
    const double t2 = now_s();
    double bev = 0;
    for (const auto& s : st.stages())
        if (s.first == "backbone_2d") bev += s.second;
    return {t2 - t0, t1 - t0, t2 - t1, bev, prof.of(Op::conv_bn_relu_chain).seconds};
}

std::string cell(const std::vector<double>& v, double scale) {
    const Spread s = spread_of(v);
    return strprintf("%8.1f [%7.1f - %7.1f]", scale * s.median, scale * s.min, scale * s.max);
}

}  // namespace

void train_precision_ab(det::Detector3D& model, const det::Batch& batch, int reps, Report* rep) {
    model.module().train();
    std::vector<double> t[2][kNumParts];
    const nn::FusedPathStats s0 = nn::fused_path_stats();
    for (int r = 0; r < reps + 2; ++r)
        for (int k = 0; k < 2; ++k) {
            model.set_train_precision(k == 0 ? nn::Precision::f32 : nn::Precision::bf16);
            const std::vector<double> s = one_step(model, batch);
            if (r < 2) continue;  // warm-ups
            for (int p = 0; p < kNumParts; ++p) t[k][p].push_back(s[size_t(p)]);
        }
    model.set_train_precision(nn::Precision::f32);
    const nn::FusedPathStats s1 = nn::fused_path_stats();
    std::printf("\ntraining step f32 vs bf16 (OPTIMIZATION.PRECISION), interleaved A B A B (%d repetitions each "
                "after 2 warm-ups; median [min - max])\n", reps);
    std::printf("  %-34s %-27s %-27s %s\n", "part", "f32 ms", "bf16 ms", "f32 / bf16 per repetition");
    for (int p = 0; p < kNumParts; ++p) {
        std::vector<double> ratio;
        for (size_t i = 0; i < t[0][p].size(); ++i) ratio.push_back(t[0][p][i] / std::max(t[1][p][i], 1e-9));
        const Spread q = spread_of(ratio);
        std::printf("  %-34s %-27s %-27s %.2f [%.2f - %.2f]\n", kParts[p], cell(t[0][p], 1e3).c_str(),
                    cell(t[1][p], 1e3).c_str(), q.median, q.min, q.max);
        const std::string key = p == 0 ? "step" : p == 1 ? "forward" : p == 2 ? "backward" : p == 3 ? "bev_forward"
                                                                                                   : "bev_chain_backward";
        rep->kv("train_f32_median_ms/" + key, 1e3 * spread_of(t[0][p]).median);
        rep->kv("train_bf16_median_ms/" + key, 1e3 * spread_of(t[1][p]).median);
        rep->kv("train_f32_over_bf16_median/" + key, q.median);
        rep->kv("train_f32_over_bf16_min/" + key, q.min), rep->kv("train_f32_over_bf16_max/" + key, q.max);
    }
    std::printf("  training chains in this comparison: %lld, of them in bf16 %lld, bf16 fallbacks to f32 %lld "
                "(optimizer step and gradient clipping not included: f32 in both)\n",
                (long long)(s1.fused_training - s0.fused_training),
                (long long)(s1.fused_training_bf16 - s0.fused_training_bf16),
                (long long)(s1.bf16_fallback - s0.bf16_fallback));
}

}  // namespace lsf::bench
