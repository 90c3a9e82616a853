// Measurement support for the sparse benchmark (see sparse_bench.h).
#include "lib/sparse/sparse_bench.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>

#if defined(__AVX512F__)
#include <immintrin.h>
#pragma GCC diagnostic ignored "-Wuninitialized"  // GCC 12 false positive in avx512fintrin.h
#endif
#ifdef LSF_WITH_ONEDNN
#include <dnnl.hpp>
#endif

#include "lib/core/check.h"

namespace lsf::sparse {

double now_s() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
double min_of(std::vector<double> v) { return v.empty() ? 0 : *std::min_element(v.begin(), v.end()); }
double median_of(std::vector<double> v) {
    if (v.empty()) return 0;
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

double fma_peak_gflops(double seconds) {
#if defined(__AVX512F__)
    double total = 0;
    double t0 = now_s();
#pragma omp parallel reduction(+ : total)
    {
        __m512 a[10];
        const __m512 b = _mm512_set1_ps(0.999999f), c = _mm512_set1_ps(1e-7f);
        for (int i = 0; i < 10; ++i) a[i] = _mm512_set1_ps(float(i));
        int64_t iters = 0;
        while (now_s() - t0 < seconds) {
            for (int r = 0; r < 10000; ++r)
                for (int i = 0; i < 10; ++i) a[i] = _mm512_fmadd_ps(a[i], b, c);
            iters += 10000;
        }
        float sink = 0;
        for (int i = 0; i < 10; ++i) sink += _mm512_reduce_add_ps(a[i]);
        total += double(iters) * 10 * 32 + (sink == 12345.f ? 1 : 0);
    }
    return total / (now_s() - t0) * 1e-9;
#else
    return 0;
#endif
}

#ifdef LSF_WITH_ONEDNN
using namespace dnnl;

double onednn_offset_gemm_seconds(const KernelMap& m, int cin, int cout, int reps) {
    engine eng(engine::kind::cpu, 0);
    stream st(eng);
    int64_t max_n = 0;
    for (int k = 0; k < m.kernel_volume; ++k) max_n = std::max(max_n, m.count(k));
    std::vector<float> a(size_t(std::max<int64_t>(max_n, 1)) * cin, 0.5f), b(size_t(cin) * cout, 0.25f),
        c(size_t(std::max<int64_t>(max_n, 1)) * cout);
    double total = 0;
    for (int k = 0; k < m.kernel_volume; ++k) {
        const int64_t n = m.count(k);
        if (n == 0) continue;
        memory::desc ad({n, cin}, memory::data_type::f32, memory::format_tag::ab);
        memory::desc bd({cin, cout}, memory::data_type::f32, memory::format_tag::ab);
        memory::desc cd({n, cout}, memory::data_type::f32, memory::format_tag::ab);
        matmul::primitive_desc pd(matmul::desc(ad, bd, cd), eng);
        matmul mm(pd);
        memory am(ad, eng, a.data()), bm(bd, eng, b.data()), cm(cd, eng, c.data());
        std::vector<double> t;
        for (int it = 0; it < reps + 2; ++it) {
            double t0 = now_s();
            mm.execute(st, {{DNNL_ARG_SRC, am}, {DNNL_ARG_WEIGHTS, bm}, {DNNL_ARG_DST, cm}});
            st.wait();
            if (it >= 2) t.push_back(now_s() - t0);
        }
        total += min_of(t);
    }
    return total;
}

double onednn_conv_gflops(int reps) {
    engine eng(engine::kind::cpu, 0);
    stream st(eng);
    const int64_t C = 128, H = 200, W = 176;
    memory::desc src_any({1, C, H, W}, memory::data_type::f32, memory::format_tag::any);
    memory::desc w_any({C, C, 3, 3}, memory::data_type::f32, memory::format_tag::any);
    memory::desc dst_any({1, C, H, W}, memory::data_type::f32, memory::format_tag::any);
    convolution_forward::desc d(prop_kind::forward_inference, algorithm::convolution_direct, src_any, w_any, dst_any,
                                {1, 1}, {1, 1}, {1, 1});
    convolution_forward::primitive_desc pd(d, eng);
    convolution_forward conv(pd);
    memory src(pd.src_desc(), eng), wts(pd.weights_desc(), eng), dst(pd.dst_desc(), eng);
    std::fill_n(static_cast<float*>(src.get_data_handle()), pd.src_desc().get_size() / 4, 0.5f);
    std::fill_n(static_cast<float*>(wts.get_data_handle()), pd.weights_desc().get_size() / 4, 0.01f);
    std::vector<double> t;
    for (int it = 0; it < reps + 2; ++it) {
        double t0 = now_s();
        conv.execute(st, {{DNNL_ARG_SRC, src}, {DNNL_ARG_WEIGHTS, wts}, {DNNL_ARG_DST, dst}});
        st.wait();
        if (it >= 2) t.push_back(now_s() - t0);
    }
    return 2.0 * C * C * 9 * H * W / min_of(t) * 1e-9;
}
#else
double onednn_offset_gemm_seconds(const KernelMap&, int, int, int) { return 0; }
double onednn_conv_gflops(int) { return 0; }
#endif

double status_mb(const char* field) {
    std::ifstream f("/proc/self/status");
    std::string line;
    while (std::getline(f, line))
        if (line.rfind(field, 0) == 0) return std::atof(line.c_str() + std::strlen(field)) / 1024.0;
    return 0;
}

std::vector<float> random_weights(int K, int cin, int cout, uint32_t seed) {
    std::mt19937 rng(seed);
    const float bound = std::sqrt(6.0f / float(K * cin));
    std::uniform_real_distribution<float> u(-bound, bound);
    std::vector<float> w(size_t(K) * cin * cout);
    for (float& v : w) v = u(rng);
    return w;
}

LayerData make_layer_data(const KernelMap& m, int cin, int cout, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-1.f, 1.f);
    LayerData d;
    d.cin = cin;
    d.cout = cout;
    d.x.resize(size_t(m.n_in) * cin);
    d.gy.resize(size_t(m.n_out) * cout);
    for (float& v : d.x) v = u(rng);
    for (float& v : d.gy) v = u(rng);
    d.w = random_weights(m.kernel_volume, cin, cout, seed + 1);
    d.y.resize(d.gy.size());
    d.dx.resize(d.x.size());
    d.dw.resize(d.w.size());
    return d;
}

namespace {
template <class T> void put(std::ofstream& f, const T& v) { f.write(reinterpret_cast<const char*>(&v), sizeof(T)); }
template <class T> void put_vec(std::ofstream& f, const std::vector<T>& v) {
    f.write(reinterpret_cast<const char*>(v.data()), std::streamsize(v.size() * sizeof(T)));
}
}  // namespace

void write_exchange(const std::string& path, const std::vector<std::string>& names,
                    const std::vector<const KernelMap*>& maps, const std::vector<LayerData>& data) {
    std::ofstream f(path, std::ios::binary);
    LSF_CHECK(f.good(), "cannot write %s", path.c_str());
    f.write("LSFSPB1\0", 8);
    put<int64_t>(f, int64_t(maps.size()));
    for (size_t i = 0; i < maps.size(); ++i) {
        const KernelMap& m = *maps[i];
        char name[32] = {0};
        std::strncpy(name, names[i].c_str(), 31);
        f.write(name, 32);
        for (int64_t v : {int64_t(m.kernel_volume), m.n_in, m.n_out, int64_t(data[i].cin), int64_t(data[i].cout),
                          int64_t(m.identity_offset)})
            put<int64_t>(f, v);
        put_vec(f, m.start);
        put_vec(f, m.in);
        put_vec(f, m.out);
        put_vec(f, data[i].x);
        put_vec(f, data[i].w);
        put_vec(f, data[i].gy);
    }
    LSF_CHECK(f.good(), "write failed: %s", path.c_str());
}

bool read_peer_results(const std::string& path, const std::vector<LayerData>& data,
                       std::vector<std::vector<float>>* y, std::vector<std::vector<float>>* dx,
                       std::vector<std::vector<float>>* dw) {
    std::ifstream f(path, std::ios::binary);
    if (!f.good()) return false;
    auto get = [&](size_t n) {
        std::vector<float> v(n);
        f.read(reinterpret_cast<char*>(v.data()), std::streamsize(n * sizeof(float)));
        return v;
    };
    for (const LayerData& d : data) {
        y->push_back(get(d.y.size()));
        dx->push_back(get(d.dx.size()));
        dw->push_back(get(d.dw.size()));
    }
    return f.good();
}

void Report::sep() {
    if (!first_) s_ += ", ";
    first_ = false;
}
void Report::kv(const std::string& k, double v) {
    sep();
    char b[64];
    std::snprintf(b, sizeof b, "%.6g", std::isfinite(v) ? v : 0.0);
    s_ += "\"" + k + "\": " + b;
}
void Report::kv(const std::string& k, const std::string& v) {
    sep();
    s_ += "\"" + k + "\": \"" + v + "\"";
}
void Report::begin_array(const std::string& k) {
    sep();
    s_ += "\"" + k + "\": [";
    first_item_ = true;
}
void Report::item(const std::vector<std::pair<std::string, double>>& fields) {
    s_ += first_item_ ? "{" : ", {";
    first_item_ = false;
    for (size_t i = 0; i < fields.size(); ++i) {
        char b[64];
        std::snprintf(b, sizeof b, "%.6g", std::isfinite(fields[i].second) ? fields[i].second : 0.0);
        s_ += (i ? ", \"" : "\"") + fields[i].first + "\": " + b;
    }
    s_ += "}";
}
void Report::end_array() { s_ += "]"; }
void Report::write(const std::string& path) const {
    const std::string tmp = path + ".tmp." + std::to_string(getpid());
    {
        std::ofstream f(tmp);
        LSF_CHECK(f.good(), "cannot write %s", tmp.c_str());
        f << s_ << "}\n";
    }
    LSF_CHECK(std::rename(tmp.c_str(), path.c_str()) == 0, "cannot rename %s to %s", tmp.c_str(), path.c_str());
}

}  // namespace lsf::sparse
