// Measurement support for `lsf bench sparse`: oneDNN reference rates at the sparse layers'
// per-offset GEMM shapes, seeded layer data, and the binary exchange file read by
// benchmarks/sparse_torch.py (the PyTorch peer: index_select -> mm -> index_add_ on the same maps).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "lib/sparse/kernel_map.h"

namespace lsf::bench {

// Sum over offsets of the best time of oneDNN matmul (n_k x cin) x (cin x cout) on dense buffers:
// the GEMM ceiling at the layer's own shapes (no gather, no scatter). 0 without oneDNN.
double onednn_offset_gemm_seconds(const sparse::KernelMap& m, int cin, int cout, int reps);

// Inputs and outputs of one benchmarked layer, exported to the PyTorch peer.
struct LayerData {
    int cin = 0, cout = 0;
    std::vector<float> x, w, gy;   // (n_in, cin), (K, cin, cout), (n_out, cout)
    std::vector<float> y, dx, dw;  // our results
};
LayerData make_layer_data(const sparse::KernelMap& m, int cin, int cout, uint32_t seed);
std::vector<float> random_weights(int K, int cin, int cout, uint32_t seed);  // Kaiming-uniform-like

// Exchange file "LSFSPB1": per layer name, K, n_in, n_out, cin, cout, identity, start, in, out, x, w, gy.
void write_exchange(const std::string& path, const std::vector<std::string>& names,
                    const std::vector<const sparse::KernelMap*>& maps, const std::vector<LayerData>& data);
// Results written back by the peer: per layer y, dx, dw (same order and shapes).
bool read_peer_results(const std::string& path, const std::vector<LayerData>& data,
                       std::vector<std::vector<float>>* y, std::vector<std::vector<float>>* dx,
                       std::vector<std::vector<float>>* dw);

}  // namespace lsf::bench
