// StackSAModuleMSG: see stack_sa_module_msg.h.
#include "detectors/model_utils/stack_sa_module_msg.h"

#include "lib/core/check.h"
#include "lib/ops/ops.h"
#include "nn/init.h"

namespace lsf::det {

StackSAModuleMSG::StackSAModuleMSG(const std::vector<double>& radii, const std::vector<int>& nsamples,
                                   const std::vector<std::vector<int>>& mlps, Rng& rng, DType dtype)
    : nn::Module("StackSAModuleMSG"), radii_(radii), nsamples_(nsamples) {
    LSF_CHECK(!radii.empty() && radii.size() == nsamples.size() && radii.size() == mlps.size(),
              "StackSAModuleMSG: %zu radii, %zu nsamples and %zu mlps must agree (and be non-empty)", radii.size(),
              nsamples.size(), mlps.size());
    auto list = register_module("mlps", std::make_shared<nn::ModuleList<>>());
    for (size_t k = 0; k < mlps.size(); ++k) {
        LSF_CHECK(mlps[k].size() >= 2, "StackSAModuleMSG: mlps[%zu] needs an input and at least one layer", k);
        LSF_CHECK(radii[k] > 0 && nsamples[k] >= 1, "StackSAModuleMSG: radius %g, nsample %d", radii[k], nsamples[k]);
        auto seq = std::make_shared<nn::Sequential>();
        std::vector<Layer> layers;
        for (size_t l = 0; l + 1 < mlps[k].size(); ++l) {
            const int64_t ci = mlps[k][l] + (l == 0 ? 3 : 0), co = mlps[k][l + 1];
            Layer L{std::make_shared<nn::Conv2d>(ci, co, 1, 1, 0, false, rng, dtype),
                    std::make_shared<nn::BatchNorm2d>(co, 1e-5, 0.1, dtype)};
            nn::kaiming_normal_(L.conv->weight, 0.0, rng);  // init_weights: BN stays 1 / 0
            seq->add(L.conv).add(L.bn).add(std::make_shared<nn::ReLU>());
            layers.push_back(L);
        }
        list->add(seq);
        out_channels_ += mlps[k].back();
        layers_.push_back(layers);
    }
}

std::vector<point::SAScale> StackSAModuleMSG::scales() const {
    std::vector<point::SAScale> sc;
    for (size_t k = 0; k < layers_.size(); ++k) {
        point::SAScale s{float(radii_[k]), nsamples_[k], {}};
        for (const Layer& L : layers_[k]) {
            const Tensor& w = L.conv->weight;  // (Cout, Cin, 1, 1) -> (Cout, Cin), gradients reach w
            s.mlp.push_back({reshape(w, {w.size(0), w.size(1)}), L.bn->weight, L.bn->bias, L.bn->running_mean,
                             L.bn->running_var});
        }
        sc.push_back(s);
    }
    return sc;
}

Tensor StackSAModuleMSG::forward(const Tensor& xyz, const std::vector<int64_t>& xyz_cnt, const Tensor& new_xyz,
                                 const std::vector<int64_t>& new_cnt, const Tensor& features, int64_t chunk) {
    std::vector<point::SAScale> sc = scales();
    Tensor out = point::stack_sa_msg_fused(xyz, xyz_cnt, new_xyz, new_cnt, features, sc, is_training(), chunk, 0.1,
                                           1e-5);
    for (auto& layers : layers_)
        for (Layer& L : layers) L.bn->track_batch();  // num_batches_tracked (the op moved the running stats)
    return out;
}

}  // namespace lsf::det
