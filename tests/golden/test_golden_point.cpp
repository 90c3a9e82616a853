// Golden test of PV-RCNN's point ops against data/golden/point_ops.lsfckp, recorded by
// tools/record_golden_point.py (a CPU rewrite of OpenPCDet's pointnet2_stack kernels and modules and
// VoxelSetAbstraction's bilinear_interpolate_torch): keypoint indices (with the repeat of a short
// frame) and ball-query indices exactly, StackSAModuleMSG (2 radii, Conv2d 1x1 + BN2d + ReLU,
// max-pool) in eval and training mode with the running statistics and every gradient, and the BEV
// sampling with its gradient.
#include <string>

#include "lib/ops/ops.h"
#include "lib/point/ball_query.h"
#include "lib/point/fps.h"
#include "lib/point/set_abstraction.h"
#include "tests/golden/golden_load.h"

using namespace lsf;
using golden::all_close;

namespace {

const golden::GoldenFile& point_file() {
    static const golden::GoldenFile g(golden::golden_path("point_ops.lsfckp"));
    return g;
}

std::vector<int64_t> counts(const char* name) { return point_file().get(name).to_vector<int64_t>(); }

// The SA scales from the recorded initial state (float64), as OpenPCDet names them: mlps.<scale>.<3 l>
// is the conv, mlps.<scale>.<3 l + 1> the BatchNorm2d.
std::vector<point::SAScale> recorded_scales() {
    const golden::GoldenFile& g = point_file();
    std::vector<point::SAScale> sc = {{0.5f, 4, {}}, {1.0f, 8, {}}};
    const int layers[2] = {2, 1};
    for (int s = 0; s < 2; ++s)
        for (int l = 0; l < layers[s]; ++l) {
            const std::string conv = "sa/init/mlps." + std::to_string(s) + "." + std::to_string(3 * l);
            const std::string bn = "sa/init/mlps." + std::to_string(s) + "." + std::to_string(3 * l + 1);
            point::SharedMlpLayer L;
            const Tensor& w = g.get(conv + ".weight");
            L.weight = reshape(w.clone(), {w.size(0), w.size(1)});
            L.gamma = g.get(bn + ".weight").clone();
            L.beta = g.get(bn + ".bias").clone();
            L.running_mean = g.get(bn + ".running_mean").clone();
            L.running_var = g.get(bn + ".running_var").clone();
            sc[size_t(s)].mlp.push_back(L);
        }
    return sc;
}

}  // namespace

TEST(GoldenPoint, KeypointsAndBallQueryIndicesExactly) {
    const golden::GoldenFile& g = point_file();
    const std::vector<int64_t> xc = counts("xyz_cnt");
    const Tensor& xyz = g.get("xyz");
    EXPECT_EQ(point::farthest_point_sample(xyz, xc, 50).to_vector<int64_t>(), g.get("fps/idx").to_vector<int64_t>());
    const Tensor& c = g.get("new_xyz");
    const float radii[2] = {0.5f, 1.0f};
    const int64_t ns[2] = {4, 8};
    for (int k = 0; k < 2; ++k) {
        point::BallQueryResult q = point::ball_query(xyz, xc, c, {50, 50}, radii[k], ns[k]);
        EXPECT_EQ(q.idx.to_vector<int32_t>(), g.get("ball/" + std::to_string(k) + "/idx").to_vector<int32_t>()) << k;
        EXPECT_EQ(q.empty.to_vector<uint8_t>(), g.get("ball/" + std::to_string(k) + "/empty").to_vector<uint8_t>()) << k;
    }
}

TEST(GoldenPoint, StackSAModuleMSGEvalAndTrain) {
    const golden::GoldenFile& g = point_file();
    const std::vector<int64_t> xc = counts("xyz_cnt"), cc = {50, 50};
    const Tensor &xyz = g.get("xyz"), &c = g.get("new_xyz");
    std::vector<point::SAScale> eval_sc = recorded_scales();
    EXPECT_TRUE(all_close("sa eval", point::stack_sa_msg(xyz, xc, c, cc, g.get("features"), eval_sc, false),
                          g.get("sa/eval/out"), 1e-10, 1e-12));

    std::vector<point::SAScale> sc = recorded_scales();
    Tensor f = g.get("features").clone();
    f.set_requires_grad(true);
    for (auto& s : sc)
        for (auto& l : s.mlp) {
            l.weight.set_requires_grad(true);
            l.gamma.set_requires_grad(true);
            l.beta.set_requires_grad(true);
        }
    Tensor out = point::stack_sa_msg(xyz, xc, c, cc, f, sc, true);
    EXPECT_TRUE(all_close("sa train", out, g.get("sa/train/out"), 1e-10, 1e-12));
    backward(sum(mul(out, g.get("sa/train/probe"))));
    EXPECT_TRUE(all_close("grad features", f.grad(), g.get("sa/train/grad/features"), 1e-8, 1e-10));
    for (int s = 0; s < 2; ++s)
        for (size_t l = 0; l < sc[size_t(s)].mlp.size(); ++l) {
            const point::SharedMlpLayer& L = sc[size_t(s)].mlp[l];
            const std::string conv = "mlps." + std::to_string(s) + "." + std::to_string(3 * l);
            const std::string bn = "mlps." + std::to_string(s) + "." + std::to_string(3 * l + 1);
            const Tensor& gw = g.get("sa/train/grad/" + conv + ".weight");
            EXPECT_TRUE(all_close(conv, L.weight.grad(), reshape(gw.clone(), {gw.size(0), gw.size(1)}), 1e-8, 1e-10));
            EXPECT_TRUE(all_close(bn + " gamma", L.gamma.grad(), g.get("sa/train/grad/" + bn + ".weight"), 1e-8, 1e-10));
            EXPECT_TRUE(all_close(bn + " beta", L.beta.grad(), g.get("sa/train/grad/" + bn + ".bias"), 1e-8, 1e-10));
            EXPECT_TRUE(all_close(bn + " mean", L.running_mean, g.get("sa/train/after/" + bn + ".running_mean"), 1e-10, 1e-12));
            EXPECT_TRUE(all_close(bn + " var", L.running_var, g.get("sa/train/after/" + bn + ".running_var"), 1e-10, 1e-12));
        }
}

TEST(GoldenPoint, BevBilinearSampling) {
    const golden::GoldenFile& g = point_file();
    Tensor map = g.get("bev/map").clone();
    map.set_requires_grad(true);
    Tensor out = bilinear_interpolate(map, g.get("bev/xy"), counts("bev/cnt"));
    EXPECT_TRUE(all_close("bev out", out, g.get("bev/out"), 1e-12, 1e-14));
    backward(sum(mul(out, g.get("bev/probe"))));
    EXPECT_TRUE(all_close("bev grad", map.grad(), g.get("bev/grad"), 1e-12, 1e-14));
}
