// StackSAModuleMSG: see stack_sa_module_msg.h.
#include "detectors/model_utils/stack_sa_module_msg.h"

#include "lib/ops/ops.h"
#include "lib/point/set_abstraction.h"
#include "nn/init.h"

namespace lsf::det {

StackSAModuleMSG::StackSAModuleMSG(const std::vector<double>& radii, const std::vector<int>& nsamples,
                                   const std::vector<std::vector<int>>& mlps, Rng& rng, DType dtype)
    : nn::Module("StackSAModuleMSG"), radii_(radii), nsamples_(nsamples) {
    LSF_CHECK(!radii.empty() && radii.size() == nsamples.size() && radii.size() == mlps.size(),
              "StackSAModuleMSG: %zu radii, %zu nsamples, %zu mlps", radii.size(), nsamples.size(), mlps.size());
    c_in_ = mlps[0].empty() ? -1 : mlps[0][0];
    mlps_ = register_module("mlps", std::make_shared<nn::ModuleList<nn::Sequential>>());
    for (const std::vector<int>& spec : mlps) {
        LSF_CHECK(spec.size() >= 2 && spec[0] == c_in_, "StackSAModuleMSG: each MLP needs [C_in = %lld, widths...]",
                  (long long)c_in_);
        auto seq = std::make_shared<nn::Sequential>();
        int64_t c = spec[0] + 3;  // use_xyz: the relative coordinates come first
        for (size_t k = 1; k < spec.size(); ++k) {
            auto conv = std::make_shared<nn::Conv2d>(c, spec[k], 1, 1, 0, false, rng, dtype);
            nn::kaiming_normal_(conv->weight, 0.0, rng);
            seq->add(conv);
            seq->add(std::make_shared<nn::BatchNorm2d>(spec[k], 1e-5, 0.1, dtype));
            seq->add(std::make_shared<nn::ReLU>());
            c = spec[k];
        }
        c_out_ += c;
        mlps_->add(seq);
    }
}

Tensor StackSAModuleMSG::forward(const Tensor& xyz, const std::vector<int64_t>& xyz_cnt, const Tensor& new_xyz,
                                 const std::vector<int64_t>& new_cnt, const Tensor& features) {
    LSF_CHECK(c_in_ == 0 ? !features.defined() : (features.defined() && features.dim() == 2 && features.size(1) == c_in_),
              "StackSAModuleMSG: expected features (N, %lld)%s, got %s", (long long)c_in_,
              c_in_ == 0 ? " (none)" : "", features.defined() ? features.str().c_str() : "none");
    // The 1x1 conv on (1, C, M, nsample) is a linear on the M * nsample rows (docs/point.md); the
    // layers' tensors are shared by handle, so the BN ops move this module's running statistics.
    std::vector<point::SAScale> scales(radii_.size());
    std::vector<nn::BatchNorm*> norms;
    double momentum = 0.1, eps = 1e-5;
    for (size_t k = 0; k < radii_.size(); ++k) {
        scales[k].radius = float(radii_[k]);
        scales[k].nsample = nsamples_[k];
        const nn::Sequential& seq = (*mlps_)[k];
        for (size_t j = 0; j + 3 <= seq.size(); j += 3) {
            auto& conv = static_cast<nn::Conv2d&>(seq[j]);
            auto& bn = static_cast<nn::BatchNorm&>(seq[j + 1]);
            scales[k].mlp.push_back({reshape(conv.weight, {conv.out_channels, conv.in_channels}), bn.weight, bn.bias,
                                     bn.running_mean, bn.running_var});
            norms.push_back(&bn);
            momentum = bn.momentum;
            eps = bn.eps;
        }
    }
    Tensor out = point::stack_sa_msg(xyz, xyz_cnt, new_xyz, new_cnt, features, scales, is_training(), momentum, eps);
    for (nn::BatchNorm* bn : norms) bn->track_batch();  // num_batches_tracked (nothing in eval mode)
    return out;
}

}  // namespace lsf::det
