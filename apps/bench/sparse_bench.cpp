// Measurement support for the sparse benchmark (see sparse_bench.h).
#include "apps/bench/sparse_bench.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>

#ifdef LSF_WITH_ONEDNN
#include <dnnl.hpp>
#endif

#include "apps/bench/bench_util.h"
#include "lib/core/check.h"

namespace lsf::bench {

using sparse::KernelMap;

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
        total += best_seconds(reps, [&] {
            mm.execute(st, {{DNNL_ARG_SRC, am}, {DNNL_ARG_WEIGHTS, bm}, {DNNL_ARG_DST, cm}});
            st.wait();
        });
    }
    return total;
}
#else
double onednn_offset_gemm_seconds(const KernelMap&, int, int, int) { return 0; }
#endif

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

}  // namespace lsf::bench
