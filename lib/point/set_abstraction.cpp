// QueryAndGroup and StackSAModuleMSG composed of recorded ops; see set_abstraction.h. The grouped
// input is built row-major (M * nsample, 3 + C) so each shared-MLP layer is one linear over all
// positions; the max over nsample is lsf::max on the (M, nsample, Cout) view. stack_sa_msg_fused
// applies the first layer before grouping (linear of the features, then group_gather) and chunks the
// centres in eval mode.
#include "lib/point/set_abstraction.h"

#include <algorithm>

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

namespace lsf::point {
namespace {

// One scale on the centres [c0, c1): ball query, the fused first layer, the remaining layers and the
// max over nsample -> (c1 - c0, Cout). first_f = features W_f^T (N, Cout0) or undefined.
Tensor sa_scale_rows(const Tensor& xyz, const std::vector<int64_t>& xyz_cnt, const Tensor& centres,
                     const std::vector<int64_t>& centre_cnt, int64_t c0, int64_t c1, const Tensor& first_f,
                     const Tensor& w_xyz, SAScale& sc, DType dtype, bool training, double momentum, double eps) {
    // The chunk's centres and their per-frame counts.
    std::vector<int64_t> cnt(centre_cnt.size(), 0);
    for (size_t b = 0, start = 0; b < centre_cnt.size(); start += size_t(centre_cnt[b]), ++b)
        cnt[b] = std::max<int64_t>(0, std::min<int64_t>(c1, int64_t(start) + centre_cnt[b]) -
                                          std::max<int64_t>(c0, int64_t(start)));
    const Tensor ctr = c0 == 0 && c1 == centres.size(0) ? centres : slice(centres, 0, c0, c1);
    const BallQueryResult q = ball_query(xyz, xyz_cnt, ctr, cnt, sc.radius, sc.nsample);
    const int64_t M = c1 - c0, S = sc.nsample;
    const Tensor g = ball_query_global_index(q, xyz_cnt, cnt);  // (M * S), -1 = empty
    Tensor rel = Tensor::empty({M * S, 3}, DType::f32);         // as query_and_group: f32, 0 when empty
    {
        const float* p = xyz.data<float>();
        const float* c = ctr.data<float>();
        float* r = rel.data<float>();
        const int64_t* gi = g.data<int64_t>();
        for (int64_t k = 0; k < M * S; ++k)
            for (int a = 0; a < 3; ++a) r[k * 3 + a] = gi[k] < 0 ? 0.f : p[gi[k] * 3 + a] - c[(k / S) * 3 + a];
    }
    if (dtype != DType::f32) rel = rel.to(dtype);
    Tensor x = linear(rel, w_xyz, Tensor());  // (M * S, Cout0)
    if (first_f.defined()) x = x + group_gather(first_f, g);
    for (size_t l = 0; l < sc.mlp.size(); ++l) {
        SharedMlpLayer& L = sc.mlp[l];
        if (l > 0) x = linear(x, L.weight, Tensor());
        x = batch_norm_relu(x, L.gamma, L.beta, L.running_mean, L.running_var, training, momentum, eps);
    }
    return max(reshape(x, {M, S, x.size(1)}), 1);  // (M, Cout)
}

}  // namespace

Tensor stack_sa_msg_fused(const Tensor& xyz, const std::vector<int64_t>& xyz_cnt, const Tensor& centres,
                          const std::vector<int64_t>& centre_cnt, const Tensor& features, std::vector<SAScale>& scales,
                          bool training, int64_t chunk, double bn_momentum, double bn_eps) {
    LSF_CHECK(!scales.empty(), "stack_sa_msg_fused: no scales");
    LSF_CHECK(xyz.dim() == 2 && xyz.size(1) == 3 && centres.dim() == 2 && centres.size(1) == 3,
              "stack_sa_msg_fused: xyz %s and centres %s must be (N, 3) and (M, 3)", xyz.str().c_str(),
              centres.str().c_str());
    LSF_CHECK(!features.defined() || (features.dim() == 2 && features.size(0) == xyz.size(0)),
              "stack_sa_msg_fused: features %s must be (N, C) with N = %lld",
              features.defined() ? features.str().c_str() : "", (long long)xyz.size(0));
    LSF_CHECK(centres.size(0) > 0, "stack_sa_msg_fused: no centres");
    LSF_CHECK(chunk >= 0, "stack_sa_msg_fused: negative chunk %lld", (long long)chunk);
    const int64_t C = features.defined() ? features.size(1) : 0, M = centres.size(0);
    const DType dtype = features.defined() ? features.dtype() : scales[0].mlp.at(0).weight.dtype();
    const int64_t step = training || chunk == 0 ? std::max<int64_t>(M, 1) : chunk;
    std::vector<Tensor> outs;
    for (SAScale& sc : scales) {
        LSF_CHECK(!sc.mlp.empty(), "stack_sa_msg_fused: scale of radius %g has no MLP layer", double(sc.radius));
        const Tensor& w0 = sc.mlp[0].weight;
        LSF_CHECK(w0.dim() == 2 && w0.size(1) == 3 + C, "stack_sa_msg_fused: first weight %s does not take 3 + %lld channels",
                  w0.str().c_str(), (long long)C);
        for (size_t l = 1; l < sc.mlp.size(); ++l)
            LSF_CHECK(sc.mlp[l].weight.dim() == 2 && sc.mlp[l].weight.size(1) == sc.mlp[l - 1].weight.size(0),
                      "stack_sa_msg_fused: layer %zu weight %s does not take %lld channels", l,
                      sc.mlp[l].weight.str().c_str(), (long long)sc.mlp[l - 1].weight.size(0));
        const Tensor w_xyz = slice(w0, 1, 0, 3);
        const Tensor first_f = C > 0 ? linear(features, slice(w0, 1, 3, 3 + C), Tensor()) : Tensor();  // (N, Cout0)
        // Every pass has at least kMinRows grouped rows: oneDNN's sgemm computes a row with other bits
        // below 16 rows (measured; from 16 rows on a row's bits do not depend on the row count, which
        // the GEMM tiling of lib/kernels relies on too), so a small last chunk joins the one before.
        constexpr int64_t kMinRows = 16;
        const int64_t step_s = std::max(step, (kMinRows + sc.nsample - 1) / sc.nsample);
        std::vector<Tensor> parts;
        for (int64_t c0 = 0, c1 = 0; c0 < M; c0 = c1) {
            c1 = std::min(M, c0 + step_s);
            if ((M - c1) * sc.nsample < kMinRows) c1 = M;
            parts.push_back(sa_scale_rows(xyz, xyz_cnt, centres, centre_cnt, c0, c1, first_f, w_xyz, sc, dtype, training,
                                          bn_momentum, bn_eps));
        }
        outs.push_back(parts.size() == 1 ? parts[0] : concat(parts, 0));
    }
    return outs.size() == 1 ? outs[0] : concat(outs, 1);
}

}  // namespace lsf::point
