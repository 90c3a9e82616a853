// Measurement helpers of the benchmarks (see bench_util.h).
#include "apps/bench/bench_util.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>

#ifdef LSF_WITH_ONEDNN
#include <dnnl.hpp>
#endif

#include "lib/core/check.h"
#include "lib/io/io_util.h"

namespace lsf::bench {

double min_of(std::vector<double> v) { return v.empty() ? 0 : *std::min_element(v.begin(), v.end()); }
double median_of(std::vector<double> v) {
    if (v.empty()) return 0;
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

double status_mb(const char* field) {
    std::ifstream f("/proc/self/status");
    std::string line;
    while (std::getline(f, line))
        if (line.rfind(field, 0) == 0) return std::atof(line.c_str() + std::strlen(field)) / 1024.0;
    return 0;
}

#ifdef LSF_WITH_ONEDNN
double onednn_conv_gflops(int reps) {
    using namespace dnnl;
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
    const double t = best_seconds(reps, [&] {
        conv.execute(st, {{DNNL_ARG_SRC, src}, {DNNL_ARG_WEIGHTS, wts}, {DNNL_ARG_DST, dst}});
        st.wait();
    });
    return 2.0 * C * C * 9 * H * W / t * 1e-9;
}
#else
double onednn_conv_gflops(int) { return 0; }
#endif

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
void Report::write(const std::string& path) const { write_file_atomic(path, s_ + "}\n"); }

}  // namespace lsf::bench
