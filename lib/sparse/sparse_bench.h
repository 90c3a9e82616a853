// Measurement support for `lsf bench sparse` (docs/performance.md): FMA calibration, oneDNN reference rates
// at the sparse layers' per-offset GEMM shapes and for a dense 3x3 conv, peak memory, a small JSON
// report writer, and the binary exchange file read by benchmarks/sparse_torch.py (the PyTorch peer).
#pragma once
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "lib/sparse/kernel_map.h"

namespace lsf::sparse {

double now_s();
double min_of(std::vector<double> v);
double median_of(std::vector<double> v);

// zmm FMA peak over all OpenMP threads: 10 independent accumulators per thread for `seconds`.
double fma_peak_gflops(double seconds);
// Sum over offsets of the best time of oneDNN matmul (n_k x cin) x (cin x cout) on dense buffers:
// the GEMM ceiling at the layer's own shapes (no gather, no scatter). 0 without oneDNN.
double onednn_offset_gemm_seconds(const KernelMap& m, int cin, int cout, int reps);
// oneDNN fp32 conv 3x3 pad 1, 128 -> 128 channels at 200 x 176 (BaseBEVBackbone's block 1): GFLOP/s.
double onednn_conv_gflops(int reps);
double status_mb(const char* field);  // a memory line of /proc/self/status ("VmRSS:", "VmHWM:") in MB
inline double peak_rss_mb() { return status_mb("VmHWM:"); }  // VmHWM of this process

// Inputs and outputs of one benchmarked layer, exported to the PyTorch peer.
struct LayerData {
    int cin = 0, cout = 0;
    std::vector<float> x, w, gy;   // (n_in, cin), (K, cin, cout), (n_out, cout)
    std::vector<float> y, dx, dw;  // our results
};
LayerData make_layer_data(const KernelMap& m, int cin, int cout, uint32_t seed);
std::vector<float> random_weights(int K, int cin, int cout, uint32_t seed);  // Kaiming-uniform-like

// Exchange file "LSFSPB1": per layer name, K, n_in, n_out, cin, cout, identity, start, in, out, x, w, gy.
void write_exchange(const std::string& path, const std::vector<std::string>& names,
                    const std::vector<const KernelMap*>& maps, const std::vector<LayerData>& data);
// Results written back by the peer: per layer y, dx, dw (same order and shapes).
bool read_peer_results(const std::string& path, const std::vector<LayerData>& data,
                       std::vector<std::vector<float>>* y, std::vector<std::vector<float>>* dx,
                       std::vector<std::vector<float>>* dw);

// A flat JSON report: {"key": value, ..., "layers": [{...}, ...]}.
class Report {
public:
    void begin() { s_ = "{"; first_ = true; }
    void kv(const std::string& k, double v);
    void kv(const std::string& k, const std::string& v);
    void begin_array(const std::string& k);
    void item(const std::vector<std::pair<std::string, double>>& fields);
    void end_array();
    void write(const std::string& path) const;  // NAME.tmp.PID then rename

private:
    void sep();
    std::string s_;
    bool first_ = true, first_item_ = true;
};

}  // namespace lsf::sparse
