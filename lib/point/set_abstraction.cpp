// QueryAndGroup and StackSAModuleMSG composed of recorded ops; see set_abstraction.h. The grouped
// input is built row-major (M * nsample, 3 + C) so each shared-MLP layer is one linear over all
// positions; the max over nsample is lsf::max on the (M, nsample, Cout) view.
#include "lib/point/set_abstraction.h"

#include "lib/core/check.h"
#include "lib/ops/ops.h"

namespace lsf::point {

Tensor query_and_group(const Tensor& xyz, const std::vector<int64_t>& xyz_cnt, const Tensor& centres,
                       const std::vector<int64_t>& centre_cnt, const Tensor& features, const BallQueryResult& q,
                       bool use_xyz) {
    LSF_CHECK(features.defined() || use_xyz, "query_and_group: no features and use_xyz off: nothing to group");
    LSF_CHECK(!features.defined() || (features.dim() == 2 && features.size(0) == xyz.size(0)),
              "query_and_group: features %s must be (N, C) with N = %lld", features.defined() ? features.str().c_str() : "",
              (long long)xyz.size(0));
    const int64_t M = q.idx.size(0), S = q.idx.size(1);
    const Tensor g = ball_query_global_index(q, xyz_cnt, centre_cnt);  // (M * S), -1 = empty
    std::vector<Tensor> parts;
    if (use_xyz) {
        Tensor rel = Tensor::empty({M * S, 3}, DType::f32);
        const float* p = xyz.data<float>();
        const float* c = centres.data<float>();
        float* r = rel.data<float>();
        const int64_t* gi = g.data<int64_t>();
        for (int64_t k = 0; k < M * S; ++k)
            for (int a = 0; a < 3; ++a) r[k * 3 + a] = gi[k] < 0 ? 0.f : p[gi[k] * 3 + a] - c[(k / S) * 3 + a];
        parts.push_back(features.defined() && features.dtype() != DType::f32 ? rel.to(features.dtype()) : rel);
    }
    if (features.defined()) parts.push_back(group_gather(features, g));
    Tensor out = parts.size() == 1 ? parts[0] : concat(parts, 1);
    return reshape(out, {M, S, out.size(1)});
}

Tensor stack_sa_msg(const Tensor& xyz, const std::vector<int64_t>& xyz_cnt, const Tensor& centres,
                    const std::vector<int64_t>& centre_cnt, const Tensor& features, std::vector<SAScale>& scales,
                    bool training, double bn_momentum, double bn_eps) {
    LSF_CHECK(!scales.empty(), "stack_sa_msg: no scales");
    std::vector<Tensor> outs;
    for (SAScale& sc : scales) {
        LSF_CHECK(!sc.mlp.empty(), "stack_sa_msg: scale of radius %g has no MLP layer", double(sc.radius));
        const BallQueryResult q = ball_query(xyz, xyz_cnt, centres, centre_cnt, sc.radius, sc.nsample);
        Tensor x = query_and_group(xyz, xyz_cnt, centres, centre_cnt, features, q, true);  // (M, S, 3 + C)
        const int64_t M = x.size(0), S = x.size(1);
        x = reshape(x, {M * S, x.size(2)});
        for (SharedMlpLayer& l : sc.mlp) {
            LSF_CHECK(l.weight.dim() == 2 && l.weight.size(1) == x.size(1),
                      "stack_sa_msg: layer weight %s does not take %lld channels", l.weight.str().c_str(),
                      (long long)x.size(1));
            x = batch_norm_relu(linear(x, l.weight, Tensor()), l.gamma, l.beta, l.running_mean, l.running_var,
                                training, bn_momentum, bn_eps);
        }
        outs.push_back(max(reshape(x, {M, S, x.size(1)}), 1));  // (M, Cout)
    }
    return outs.size() == 1 ? outs[0] : concat(outs, 1);
}

}  // namespace lsf::point
