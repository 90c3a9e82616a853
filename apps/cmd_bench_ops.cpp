// `lsf bench ops`: dense-primitive benchmark (docs/performance.md protocol). One run: FMA calibration at
// start and end, oneDNN's own conv2d primitive (blocked layouts, no reorders) against this engine's
// conv2d forward and forward + backward through autograd on SECOND's main BEV layer (128 -> 128,
// 3x3, pad 1, 200 x 176, batch 1), BN + ReLU fused vs separate, matmul shapes and the per-op
// autograd overhead. Two warm-ups, then A B A B interleaved repeats; min and median reported.
//   lsf bench ops [--repeats 10] [--threads N] [--json FILE]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <random>
#include <string>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "apps/bench/fma_peak.h"
#include "apps/cli.h"
#include "lib/kernels/conv2d_onednn.h"
#include "lib/kernels/conv2d_ref.h"
#include "lib/io/io_util.h"
#include "lib/ops/ops.h"

namespace {

using namespace lsf;
using Fn = std::function<void()>;

struct Stat {
    std::vector<double> t;  // seconds per repeat
    double min() const { return *std::min_element(t.begin(), t.end()); }
    double median() const {
        std::vector<double> s = t;
        std::sort(s.begin(), s.end());
        return s.size() % 2 ? s[s.size() / 2] : 0.5 * (s[s.size() / 2 - 1] + s[s.size() / 2]);
    }
};

double seconds_of(const Fn& f) {
    auto t0 = std::chrono::steady_clock::now();
    f();
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Two warm-ups of each, then `repeats` rounds of A B A B ...
void interleave(const std::vector<Fn>& fns, int repeats, std::vector<Stat>& out) {
    out.assign(fns.size(), Stat());
    for (int w = 0; w < 2; ++w)
        for (const Fn& f : fns) f();
    for (int r = 0; r < repeats; ++r)
        for (size_t i = 0; i < fns.size(); ++i) out[i].t.push_back(seconds_of(fns[i]));
}

Tensor random_f32(const Shape& shape, uint64_t seed, double scale = 1.0) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<float> nd(0.f, float(scale));
    Tensor t = Tensor::empty(shape);
    for (int64_t i = 0; i < t.numel(); ++i) t.data<float>()[i] = nd(rng);
    return t;
}

// Results, printed as they come and collected for --json.
struct Report {
    std::string json = "{\n";
    double peak = 0;
    void row(const std::string& key, const std::string& what, const Stat& s, double flops) {
        const double gf = flops > 0 ? flops / s.min() * 1e-9 : 0;
        std::printf("  %-44s min %9.3f ms  median %9.3f ms", what.c_str(), s.min() * 1e3, s.median() * 1e3);
        if (flops > 0) std::printf("  %7.1f GFLOP/s (%4.1f%% of peak)", gf, 100 * gf / peak);
        std::printf("\n");
        json += strprintf("  \"%s\": {\"min_ms\": %.4f, \"median_ms\": %.4f, \"gflops\": %.2f},\n", key.c_str(),
                          s.min() * 1e3, s.median() * 1e3, gf);
    }
    void value(const std::string& key, double v) { json += strprintf("  \"%s\": %.6g,\n", key.c_str(), v); }
};

int app_threads() {
#ifdef _OPENMP
    return omp_get_max_threads();
#else
    return 1;
#endif
}

double max_abs_diff(const Tensor& a, const Tensor& b) {
    double m = 0;
    for (int64_t i = 0; i < a.numel(); ++i) m = std::max(m, double(std::abs(a.data<float>()[i] - b.data<float>()[i])));
    return m;
}

// SECOND's BEV layer: ours vs oneDNN direct, forward and forward + backward.
void bench_conv(Report& rep, int repeats) {
    const auto s = kernels::conv2d_shape(1, 128, 200, 176, 128, 3, 3, 1, 1);
    std::printf("\nconv2d 128->128 3x3 pad 1 @ 200x176, batch 1 (%.2f GFLOP forward, 3x for forward+backward)\n",
                s.flops() * 1e-9);
    Tensor x = random_f32({1, 128, 200, 176}, 1), w = random_f32({128, 128, 3, 3}, 2, 0.03);
    Tensor g = random_f32({1, 128, 200, 176}, 3);
    // Correctness in the same run: our forward against the direct-loop reference kernel.
    Tensor ref = Tensor::empty({1, 128, 200, 176});
    kernels::conv2d_fwd_ref<float>(s, x.data<float>(), w.data<float>(), nullptr, ref.data<float>());
    const double diff = max_abs_diff(conv2d(x, w, Tensor(), 1, 1), ref);
    std::printf("  max |ours - reference| forward: %.3g\n", diff);
    rep.value("conv2d_max_abs_diff_vs_ref", diff);
#ifdef LSF_WITH_ONEDNN
    kernels::Conv2dOnednnDirect direct(s, false);
    std::printf("  oneDNN implementation: %s\n", direct.impl_name());
    Fn dnnl_fwd = [&] { direct.forward(); };
    Fn dnnl_fwd_bwd = [&] { direct.forward(); direct.backward(); };
#endif
    Fn ours_fwd = [&] { NoGradGuard ng; conv2d(x, w, Tensor(), 1, 1); };
    Tensor xl = x.clone().set_requires_grad(), wl = w.clone().set_requires_grad();
    Fn ours_fwd_bwd = [&] {
        xl.zero_grad();
        wl.zero_grad();
        Tensor y = conv2d(xl, wl, Tensor(), 1, 1);
        lsf::backward(y, g);
    };
    std::vector<Stat> st;
#ifdef LSF_WITH_ONEDNN
    interleave({dnnl_fwd, ours_fwd}, repeats, st);
    rep.row("conv2d_fwd_onednn_direct", "oneDNN direct forward", st[0], s.flops());
    rep.row("conv2d_fwd_ours", "ours conv2d forward (NCHW in/out)", st[1], s.flops());
    const double r_fwd = st[0].min() / st[1].min();
    interleave({dnnl_fwd_bwd, ours_fwd_bwd}, repeats, st);
    rep.row("conv2d_fwd_bwd_onednn_direct", "oneDNN direct forward+backward", st[0], 3 * s.flops());
    rep.row("conv2d_fwd_bwd_ours", "ours forward+backward (autograd)", st[1], 3 * s.flops());
    const double r_fb = st[0].min() / st[1].min();
    std::printf("  ratio ours/oneDNN (speed, min): forward %.3f (target >= 0.9), forward+backward %.3f (>= 0.8)\n",
                r_fwd, r_fb);
    rep.value("conv2d_fwd_ratio", r_fwd);
    rep.value("conv2d_fwd_bwd_ratio", r_fb);
#else
    interleave({ours_fwd, ours_fwd_bwd}, repeats, st);
    rep.row("conv2d_fwd_ours", "ours conv2d forward (reference kernel)", st[0], s.flops());
    rep.row("conv2d_fwd_bwd_ours", "ours forward+backward (reference kernel)", st[1], 3 * s.flops());
#endif
}

// The other dense layers of SECOND's BEV backbone, ours only.
void bench_bev_layers(Report& rep, int repeats) {
    std::printf("\nother BaseBEVBackbone layers (ours, forward, no grad)\n");
    Tensor x1 = random_f32({1, 128, 200, 176}, 4), x2 = random_f32({1, 256, 100, 88}, 5);
    Tensor w_down = random_f32({256, 128, 3, 3}, 6, 0.03), w_up = random_f32({256, 128, 2, 2}, 7, 0.03);
    Tensor w_up1 = random_f32({128, 256, 1, 1}, 8, 0.03);
    std::vector<Stat> st;
    interleave({[&] { NoGradGuard ng; conv2d(x1, w_down, Tensor(), 2, 1); },
                [&] { NoGradGuard ng; conv_transpose2d(x2, w_up, Tensor(), 2, 0); },
                [&] { NoGradGuard ng; conv_transpose2d(x1, w_up1, Tensor(), 1, 0); }},
               repeats, st);
    rep.row("conv2d_s2_128_256", "conv2d 128->256 3x3 s2 @ 200x176", st[0], 2.0 * 256 * 128 * 9 * 100 * 88);
    rep.row("deconv_k2s2_256_128", "conv_transpose2d 256->128 k2 s2 @ 100x88", st[1], 2.0 * 256 * 128 * 4 * 100 * 88);
    rep.row("deconv_k1_128_256", "conv_transpose2d 128->256 k1 @ 200x176", st[2], 2.0 * 256 * 128 * 200 * 176);
}

// batch_norm + relu as two ops vs batch_norm_relu, training mode, forward + backward.
void bench_bn(Report& rep, int repeats) {
    std::printf("\nBN (train) + ReLU on (1, 128, 200, 176), forward+backward\n");
    Tensor x = random_f32({1, 128, 200, 176}, 9).set_requires_grad(), g = random_f32({1, 128, 200, 176}, 10);
    Tensor gamma = Tensor::ones({128}).set_requires_grad(), beta = Tensor::zeros({128}).set_requires_grad();
    Tensor rm = Tensor::zeros({128}), rv = Tensor::ones({128});
    auto run = [&](bool fused) {
        x.zero_grad(), gamma.zero_grad(), beta.zero_grad();
        Tensor y = fused ? batch_norm_relu(x, gamma, beta, rm, rv, true) : relu(batch_norm(x, gamma, beta, rm, rv, true));
        lsf::backward(y, g);
    };
    std::vector<Stat> st;
    interleave({[&] { run(false); }, [&] { run(true); }}, repeats, st);
    rep.row("bn_relu_separate", "batch_norm then relu", st[0], 0);
    rep.row("bn_relu_fused", "batch_norm_relu (fused)", st[1], 0);
}

void bench_matmul(Report& rep, int repeats) {
    std::printf("\nmatmul (ours: oneDNN sgemm when built with oneDNN, else Eigen)\n");
    struct Case { int64_t M, K, N; };
    for (Case c : {Case{20000, 64, 64}, Case{512, 512, 512}, Case{2048, 2048, 2048}}) {
        Tensor a = random_f32({c.M, c.K}, 11), b = random_f32({c.K, c.N}, 12);
        std::vector<Stat> st;
        interleave({[&] { NoGradGuard ng; matmul(a, b); }}, c.M == 2048 ? std::max(3, repeats / 2) : repeats, st);
        const std::string name = strprintf("%lldx%lldx%lld", (long long)c.M, (long long)c.K, (long long)c.N);
        rep.row("matmul_" + name, "matmul " + name, st[0], 2.0 * double(c.M * c.K * c.N));
    }
}

// Time a chain of tiny ops with and without recording; the difference per op is the overhead.
void bench_autograd(Report& rep, int repeats) {
    const int n_ops = 5000;
    Tensor leaf = Tensor::full({4}, 0.5).set_requires_grad();
    Tensor plain = Tensor::full({4}, 0.5);
    auto chain = [n_ops](const Tensor& x0) {
        Tensor x = x0;
        for (int i = 0; i < n_ops; ++i) x = mul_scalar(x, 1.0001);
        return x;
    };
    Tensor last;
    std::vector<Stat> st;
    interleave({[&] { last = chain(plain); }, [&] { last = chain(leaf); },
                [&] { leaf.zero_grad(); lsf::backward(sum(chain(leaf))); }},
               repeats, st);
    const double per_plain = st[0].min() / n_ops * 1e6, per_rec = st[1].min() / n_ops * 1e6;
    const double per_fb = st[2].min() / n_ops * 1e6;
    std::printf("\nautograd overhead (chain of %d mul_scalar on 4 floats)\n", n_ops);
    std::printf("  per op: %.2f us without recording, %.2f us recording -> overhead %.2f us/op (target <= 5);"
                " forward+backward %.2f us/op\n", per_plain, per_rec, per_rec - per_plain, per_fb);
    rep.value("autograd_op_plain_us", per_plain);
    rep.value("autograd_op_recording_us", per_rec);
    rep.value("autograd_overhead_us", per_rec - per_plain);
    rep.value("autograd_op_fwd_bwd_us", per_fb);
}

std::string first_line_of(const char* cmd_or_path, bool is_cmd) {
    FILE* f = is_cmd ? popen(cmd_or_path, "r") : std::fopen(cmd_or_path, "r");
    char buf[256] = {0};
    if (f) {
        if (!std::fgets(buf, sizeof buf, f)) buf[0] = 0;
        is_cmd ? pclose(f) : std::fclose(f);
    }
    std::string s = buf;
    while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.pop_back();
    return s;
}

// The run's context (docs/performance.md): source revision, thread environment, machine load.
void print_context(Report& rep) {
    const std::string sha = first_line_of("git -C " LSF_SOURCE_DIR " rev-parse --short HEAD 2>/dev/null", true);
    const char* vars[] = {"OMP_NUM_THREADS", "OMP_PROC_BIND", "OMP_PLACES", "LSF_NUM_THREADS"};
    std::string env;
    for (const char* v : vars) env += strprintf("%s=%s ", v, std::getenv(v) ? std::getenv(v) : "(unset)");
    const std::string load = first_line_of("/proc/loadavg", false);
    std::printf("git %s | %s| threads %d | loadavg %s\n", sha.c_str(), env.c_str(), app_threads(), load.c_str());
    rep.json += strprintf("  \"git\": \"%s\",\n  \"env\": \"%s\",\n  \"loadavg_start\": \"%s\",\n", sha.c_str(),
                          env.c_str(), load.c_str());
}

int run_bench_ops(int argc, char** argv) {
    app::Args a(argc, argv, {"--json", "--repeats", "--threads"}, {"--help"});
    if (a.has("--help")) {
        std::printf("usage: lsf bench ops [--repeats N (10)] [--threads N] [--json FILE]\n"
                    "  conv2d vs oneDNN direct (SECOND BEV layer), other BEV layers, BN+ReLU, matmul,\n"
                    "  autograd overhead; FMA calibration at start and end (exit 3 if they differ > 10%%)\n");
        return 0;
    }
    const int repeats = int(a.integer("--repeats", 10, 1, 1000000));
    app::set_threads(a);
    Report rep;
    print_context(rep);
    const double peak0 = bench::fma_peak_gflops(1.0);
    rep.peak = peak0;
    std::printf("FMA calibration (%s, all threads): %.1f GFLOP/s at start\n", bench::fma_peak_isa(), peak0);
    bench_conv(rep, repeats);
    bench_bev_layers(rep, repeats);
    bench_bn(rep, repeats);
    bench_matmul(rep, repeats);
    bench_autograd(rep, repeats);
    const double peak1 = bench::fma_peak_gflops(1.0);
    const double drift = std::abs(peak1 - peak0) / peak0;
    std::printf("\nFMA calibration at end: %.1f GFLOP/s (drift %.1f%%%s)\n", peak1, 100 * drift,
                drift > 0.10 ? ": > 10%, discard this run" : "");
    const std::string load = first_line_of("/proc/loadavg", false);
    std::printf("loadavg at end: %s\n", load.c_str());
    rep.json += strprintf("  \"loadavg_end\": \"%s\",\n", load.c_str());
    rep.value("fma_peak_start_gflops", peak0);
    rep.value("fma_peak_end_gflops", peak1);
    rep.json += strprintf("  \"repeats\": %d,\n  \"valid\": %s\n}\n", repeats, drift > 0.10 ? "false" : "true");
    if (a.has("--json")) {
        const std::string path = a.str("--json");
        write_file_atomic(path, rep.json);
        std::printf("wrote %s\n", path.c_str());
    }
    return drift > 0.10 ? 3 : 0;
}

}  // namespace

LSF_COMMAND("bench ops", "dense-primitive benchmark: conv2d vs oneDNN, matmul, autograd overhead", run_bench_ops);
