// Golden test of SECOND's dense part against PyTorch (docs/DEVELOPING.md, golden tests):
// BaseBEVBackbone + AnchorHeadSingle on a reduced 16 x 16 BEV map with seeded weights, compared
// with OpenPCDet's modules run in float64 by tools/record_golden.py (data/golden/bev_head.lsfckp):
// state_dict names/shapes/order, train- and eval-mode forward, input and parameter gradients of a
// fixed probe loss, BatchNorm running statistics after one step, anchors and target assignment
// (1 and 3 classes), and an 8-step adam_onecycle loss trajectory of the RPN loss (focal + smooth-L1
// + direction CE) on fixed anchor targets. SECONDHead: test_golden_roi.cpp.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>

#include "detectors/backbones_2d/base_bev_backbone.h"
#include "detectors/dense_heads/anchor_head_single.h"
#include "lib/ops/ops.h"
#include "nn/optim/build.h"
#include "nn/param_store.h"
#include "tests/golden/golden_load.h"

namespace lsf::det {
namespace {

using golden::all_close;
using golden::golden_file;
using golden::GoldenFile;

// The recorded model, composed under OpenPCDet's module names (backbone_2d, dense_head).
struct GoldenNet {
    std::shared_ptr<nn::Module> net = std::make_shared<nn::Module>("Net");
    std::shared_ptr<BaseBEVBackbone> bev;
    std::shared_ptr<AnchorHeadSingle> head;
};

GoldenNet build_net(const GoldenFile& g, bool load_init = true) {
    const std::vector<int> in = g.ints("cfg/input_shape");  // B, C, H, W
    BaseBEVBackboneConfig bc;
    bc.layer_nums = g.ints("cfg/LAYER_NUMS");
    bc.layer_strides = g.ints("cfg/LAYER_STRIDES");
    bc.num_filters = g.ints("cfg/NUM_FILTERS");
    bc.upsample_strides = g.ints("cfg/UPSAMPLE_STRIDES");
    bc.num_upsample_filters = g.ints("cfg/NUM_UPSAMPLE_FILTERS");
    AnchorGeneratorConfig car;  // one class, one size, the recorded rotations, feature stride 8
    car.anchor_rotations = g.doubles("cfg/anchor_rotations");
    AnchorHeadConfig hc;
    hc.anchor_generator_config = {car};
    // 0.1 m voxels, stride 8: the anchor grid is W x H = the backbone's output map
    const double sx = 0.8 * in[3], sy = 0.8 * in[2];
    const sparse::GridInfo grid = sparse::make_grid_info({0, -sy / 2, -3, sx, sy / 2, 1}, {0.1, 0.1, 0.1}, 8);
    Rng rng(1);  // overwritten by the recorded weights
    GoldenNet m;
    m.bev = m.net->register_module("backbone_2d", std::make_shared<BaseBEVBackbone>(bc, in[1], rng));
    m.head = m.net->register_module(
        "dense_head", std::make_shared<AnchorHeadSingle>(hc, std::vector<std::string>{"Car"},
                                                         m.bev->num_bev_features(), grid, rng));
    if (load_init) nn::load_state_dict(*m.net, g.with_prefix("init/"), /*strict=*/true, g.path() + " init/");
    return m;
}

std::map<std::string, Tensor> forward(GoldenNet& m, const Tensor& x) {
    Backbone2dOutput b = m.bev->forward(x);
    DenseHeadOutput h = m.head->forward(b.spatial_features_2d);
    return {{"spatial_features_2d", b.spatial_features_2d}, {"spatial_features_1x", b.block_outputs.at(0)},
            {"spatial_features_2x", b.block_outputs.at(1)}, {"cls_preds", h.cls_preds},
            {"box_preds", h.box_preds}, {"dir_cls_preds", h.dir_cls_preds}};
}

// OpenPCDet keeps the head outputs as (B, H, W, A*C); lsf3d as (B, H*W*A, C): the same memory order.
Tensor as_shape_of(const Tensor& ref, const Tensor& like) { return reshape(ref, like.shape()); }

// Train or eval mode: forward, probe loss sum(out * probe), backward; compare everything recorded.
void check_mode(const std::string& mode, bool train) {
    const GoldenFile& g = golden_file();
    GoldenNet m = build_net(g);
    m.net->train(train);
    Tensor x = g.get("input/spatial_features").clone();
    x.set_requires_grad(true);
    std::map<std::string, Tensor> out = forward(m, x);
    Tensor loss = Tensor::zeros({});
    for (const auto& p : g.with_prefix("probe/")) loss = loss + sum(mul(out.at(p.name), as_shape_of(p.tensor, out.at(p.name))));
    backward(loss);
    const double ref_loss = g.get(mode + "/probe_loss").item();
    EXPECT_NEAR(loss.item(), ref_loss, 1e-4 * std::abs(ref_loss) + 1e-3) << mode << " probe loss";
    double worst_out = 0, worst_grad = 0;
    for (const auto& [name, t] : out) {
        const Tensor ref = as_shape_of(g.get(mode + "/out/" + name), t);
        EXPECT_TRUE(all_close(mode + " " + name, t, ref));
        worst_out = std::max(worst_out, golden::max_scaled_error(t, ref));
    }
    ASSERT_TRUE(x.grad().defined());
    EXPECT_TRUE(all_close(mode + " d loss / d spatial_features", x.grad(), g.get(mode + "/grad/spatial_features")));
    worst_grad = golden::max_scaled_error(x.grad(), g.get(mode + "/grad/spatial_features"));
    int n_params = 0;
    for (const nn::NamedTensor& p : m.net->named_parameters()) {
        ASSERT_TRUE(p.tensor.grad().defined()) << mode << ": no gradient for " << p.name;
        const Tensor& ref = g.get(mode + "/grad/" + p.name);
        EXPECT_TRUE(all_close(mode + " d loss / d " + p.name, p.tensor.grad(), ref));
        worst_grad = std::max(worst_grad, golden::max_scaled_error(p.tensor.grad(), ref));
        if (std::getenv("LSF_GOLDEN_VERBOSE"))
            std::printf("[golden] %s d/d %s: %.3e\n", mode.c_str(), p.name.c_str(),
                        golden::max_scaled_error(p.tensor.grad(), ref));
        ++n_params;
    }
    EXPECT_EQ(n_params, int(g.with_prefix(mode + "/grad/").size()) - 1);  // every recorded parameter gradient
    // Buffers: train mode updates the running statistics once; eval mode leaves them untouched.
    for (const nn::NamedTensor& b : m.net->named_buffers()) {
        const Tensor& ref = train ? g.get("train/state/" + b.name) : g.get("init/" + b.name);
        if (b.tensor.dtype() == DType::i64)
            EXPECT_EQ(b.tensor.item(), ref.item()) << mode << " " << b.name;
        else
            EXPECT_TRUE(all_close(mode + " " + b.name + " after the step", b.tensor, ref, 1e-5, 1e-6));
    }
    std::printf("[golden] %s: max |err| / max|ref|: outputs %.2e, gradients %.2e\n", mode.c_str(), worst_out,
                worst_grad);
}

TEST(Golden, StateDictMatchesOpenPCDet) {
    // Names, order, dtypes and shapes of OpenPCDet's state_dict (backbone_2d.blocks.0.1.weight, ...).
    const GoldenFile& g = golden_file();
    GoldenNet m = build_net(g, /*load_init=*/false);
    const std::vector<nn::NamedTensor> ours = m.net->state_dict(), ref = g.with_prefix("init/");
    ASSERT_EQ(ours.size(), ref.size());
    for (size_t i = 0; i < ours.size(); ++i) {
        EXPECT_EQ(ours[i].name, ref[i].name) << "state_dict entry " << i;
        EXPECT_EQ(ours[i].tensor.shape(), ref[i].tensor.shape()) << ref[i].name;
        EXPECT_EQ(ours[i].tensor.dtype(), ref[i].tensor.dtype()) << ref[i].name;
    }
    EXPECT_NO_THROW(nn::load_state_dict(*m.net, ref, /*strict=*/true, "golden init/"));
}

TEST(Golden, TrainModeForwardBackwardAndRunningStats) { check_mode("train", true); }

TEST(Golden, EvalModeForwardBackward) { check_mode("eval", false); }

std::vector<AnchorTargets> recorded_targets(const GoldenFile& g) {
    const Tensor& labels = g.get("targets/labels");  // (B, N) i32
    const Tensor& reg = g.get("targets/reg_targets");  // (B, N, 7)
    const int64_t B = labels.size(0), N = labels.size(1);
    std::vector<AnchorTargets> t(static_cast<size_t>(B));
    for (int64_t b = 0; b < B; ++b) {
        t[size_t(b)].labels.assign(labels.data<int32_t>() + b * N, labels.data<int32_t>() + (b + 1) * N);
        t[size_t(b)].reg_targets.assign(reg.data<float>() + b * N * 7, reg.data<float>() + (b + 1) * N * 7);
        for (int32_t l : t[size_t(b)].labels) t[size_t(b)].reg_weights.push_back(l > 0 ? 1.f : 0.f);
    }
    return t;
}

TEST(Golden, AnchorsAndTargetAssignment) {
    // AnchorGenerator (align_center False) and AxisAlignedTargetAssigner on three frames: five cars,
    // a car outside the range (IoU 0 everywhere: no forced positive) next to one inside, no cars.
    const GoldenFile& g = golden_file();
    GoldenNet m = build_net(g);
    const AnchorSet& anchors = m.head->anchors();
    const Tensor& ref_anchors = g.get("assign/anchors");
    const Tensor ours = Tensor::from_vector<float>(anchors.anchors, {anchors.count(), 7});
    EXPECT_TRUE(all_close("anchors", ours, ref_anchors, 1e-6, 1e-7));
    const Tensor& labels = g.get("assign/labels");  // (F, N) i32
    const int64_t F = labels.size(0), N = labels.size(1);
    ASSERT_EQ(N, anchors.count());
    std::vector<GtBoxes> gt(static_cast<size_t>(F));
    for (int64_t f = 0; f < F; ++f) {
        gt[size_t(f)].boxes = g.get("assign/gt_boxes/" + std::to_string(f)).to_vector<float>();
        gt[size_t(f)].labels.assign(gt[size_t(f)].boxes.size() / 7, 1);
    }
    const std::vector<AnchorTargets> t = m.head->assign_targets(gt);
    const Tensor& reg = g.get("assign/reg_targets");
    const Tensor& regw = g.get("assign/reg_weights");
    for (int64_t f = 0; f < F; ++f) {
        int shown = 0, pos = 0;
        for (int64_t n = 0; n < N; ++n) {
            const int32_t want = labels.data<int32_t>()[f * N + n], got = t[size_t(f)].labels[size_t(n)];
            pos += want > 0;
            if (got != want && shown++ < 5)
                ADD_FAILURE() << "frame " << f << " anchor " << n << ": label " << got << ", OpenPCDet " << want;
        }
        EXPECT_EQ(shown, 0) << "frame " << f << ": label mismatches";
        const std::string fs = "frame " + std::to_string(f);
        EXPECT_TRUE(all_close(fs + " reg_targets", Tensor::from_vector<float>(t[size_t(f)].reg_targets, {N, 7}),
                              reshape(slice(reg, 0, f, f + 1), {N, 7}), 1e-5, 1e-6));
        EXPECT_TRUE(all_close(fs + " reg_weights", Tensor::from_vector<float>(t[size_t(f)].reg_weights, {N}),
                              reshape(slice(regw, 0, f, f + 1), {N}), 0, 0));
        std::printf("[golden] assignment %s: %d positives\n", fs.c_str(), pos);
    }
}

TEST(Golden, ThreeClassAnchorsAndTargetAssignment) {
    // KITTI's Car / Pedestrian / Cyclist anchors (sizes, bottom heights, per-class thresholds) in
    // OpenPCDet's (y, x, class, rotation) order; each class assigned against its own GTs only.
    const GoldenFile& g = golden_file();
    const std::vector<int> in = g.ints("cfg/input_shape");
    const double sx = 0.8 * in[3], sy = 0.8 * in[2];
    AnchorHeadConfig hc;  // default: kitti_default_anchors()
    for (AnchorGeneratorConfig& a : hc.anchor_generator_config) a.anchor_rotations = g.doubles("cfg/anchor_rotations");
    Rng rng(4);
    AnchorHeadSingle head(hc, {"Car", "Pedestrian", "Cyclist"}, 8,
                          sparse::make_grid_info({0, -sy / 2, -3, sx, sy / 2, 1}, {0.1, 0.1, 0.1}, 8), rng);
    const AnchorSet& anchors = head.anchors();
    EXPECT_TRUE(all_close("3-class anchors", Tensor::from_vector<float>(anchors.anchors, {anchors.count(), 7}),
                          g.get("assign3/anchors"), 1e-6, 1e-7));
    const Tensor& labels = g.get("assign3/labels");  // (F, N)
    const int64_t F = labels.size(0), N = labels.size(1);
    ASSERT_EQ(N, anchors.count());
    std::vector<GtBoxes> gt(static_cast<size_t>(F));
    for (int64_t f = 0; f < F; ++f) {
        gt[size_t(f)].boxes = g.get("assign3/gt_boxes/" + std::to_string(f)).to_vector<float>();
        for (int32_t l : g.get("assign3/gt_labels/" + std::to_string(f)).to_vector<int32_t>())
            gt[size_t(f)].labels.push_back(l);
    }
    const std::vector<AnchorTargets> t = head.assign_targets(gt);
    for (int64_t f = 0; f < F; ++f) {
        const AnchorTargets& a = t[size_t(f)];
        int shown = 0;
        std::vector<float> pos_codes;
        for (int64_t n = 0; n < N; ++n) {
            const int32_t want = labels.data<int32_t>()[f * N + n], got = a.labels[size_t(n)];
            if (got != want && shown++ < 5)
                ADD_FAILURE() << "frame " << f << " anchor " << n << " (location " << n / 6 << ", slot " << n % 6
                              << "): label " << got << ", OpenPCDet " << want;
            EXPECT_EQ(a.reg_weights[size_t(n)], want > 0 ? 1.f : 0.f) << "frame " << f << " anchor " << n;
            const float* r = a.reg_targets.data() + n * 7;
            if (want > 0) {
                pos_codes.insert(pos_codes.end(), r, r + 7);
            } else {
                for (int k = 0; k < 7; ++k) ASSERT_EQ(r[k], 0.f) << "frame " << f << " anchor " << n;
            }
        }
        EXPECT_EQ(shown, 0) << "frame " << f << ": label mismatches";
        const Tensor& ref = g.get("assign3/pos_reg_targets/" + std::to_string(f));
        EXPECT_EQ(int64_t(pos_codes.size()), ref.numel()) << "frame " << f << ": number of positives x 7";
        if (int64_t(pos_codes.size()) == ref.numel()) {
            EXPECT_TRUE(all_close("frame " + std::to_string(f) + " positive codes",
                                  Tensor::from_vector<float>(pos_codes, ref.shape()), ref, 1e-5, 1e-6));
        }
        std::printf("[golden] 3-class assignment frame %lld: %lld positives\n", (long long)f, (long long)ref.size(0));
    }
}

TEST(Golden, AdamOneCycleLossTrajectory) {
    // OpenPCDet's train_one_epoch: lr_scheduler.step(it), forward, RPN loss, backward,
    // clip_grad_norm_(GRAD_NORM_CLIP), OptimWrapper.step (true weight decay, Adam betas (0.9, 0.99)).
    const GoldenFile& g = golden_file();
    GoldenNet m = build_net(g);
    m.net->train();
    const AnchorSet& anchors = m.head->anchors();
    const std::vector<double> rot = g.doubles("cfg/anchor_rotations");
    for (int64_t n = 0; n < anchors.count(); ++n)  // the recorder assumes (y, x, rotation) anchor order
        ASSERT_NEAR(anchors.anchor(n)[6], rot[size_t(n) % rot.size()], 1e-6) << "anchor " << n;
    const std::vector<double> o = g.doubles("cfg/opt");
    nn::OptimizationConfig oc;
    oc.optimizer = "adam_onecycle";
    oc.lr = o[0];
    oc.weight_decay = o[1];
    oc.moms = {o[2], o[3]};
    oc.div_factor = o[4];
    oc.pct_start = o[5];
    oc.grad_norm_clip = o[6];
    oc.num_epochs = 1;
    const int steps = int(o[7]);
    nn::ParamStore store(*m.net);
    std::unique_ptr<nn::Optimizer> opt = nn::build_optimizer(store, oc);
    std::unique_ptr<nn::LrSchedule> sched = nn::build_scheduler(oc, steps);
    const std::vector<AnchorTargets> targets = recorded_targets(g);
    const Tensor x = g.get("input/spatial_features");
    const std::vector<double> ref = g.doubles("trajectory/loss");  // (steps, 7)
    ASSERT_EQ(ref.size(), size_t(steps) * 7);
    double worst_loss = 0;
    for (int it = 0; it < steps; ++it) {
        sched->step(it, *opt);
        opt->zero_grad();
        DenseHeadOutput out = m.head->forward(m.bev->forward(x).spatial_features_2d);
        RpnLoss l = m.head->loss(out, targets);
        backward(l.total);
        const double gn = nn::clip_grad_norm(store, oc.grad_norm_clip);
        opt->step();
        const double* r = ref.data() + it * 7;
        const double got[7] = {l.total.item(), l.cls.item(), l.loc.item(), l.dir.item(), opt->lr(), opt->momentum(), gn};
        const char* what[7] = {"total", "cls", "loc", "dir", "lr", "mom", "grad norm"};
        for (int k = 0; k < 7; ++k)
            EXPECT_NEAR(got[k], r[k], (k >= 4 && k <= 5 ? 1e-9 : 2e-4) * std::abs(r[k]) + 1e-6)
                << "step " << it << " " << what[k];
        for (int k = 0; k < 4; ++k) worst_loss = std::max(worst_loss, std::abs(got[k] - r[k]) / std::abs(r[k]));
        std::printf("[golden] step %d loss %.6f ref %.6f (cls %.6f loc %.6f dir %.6f) |g| %.4f ref %.4f\n", it,
                    got[0], r[0], got[1], got[2], got[3], gn, r[6]);
    }
    double worst = 0;
    for (const nn::NamedTensor& p : m.net->state_dict()) {
        if (p.tensor.dtype() == DType::i64) continue;
        const Tensor& want = g.get("trajectory/final/" + p.name);
        EXPECT_TRUE(all_close("after " + std::to_string(steps) + " steps: " + p.name, p.tensor, want, 1e-3, 1e-3));
        worst = std::max(worst, golden::max_scaled_error(p.tensor, want));
    }
    std::printf("[golden] %d steps: loss terms max rel err %.2e; final state max |err| / max|ref| %.2e\n", steps,
                worst_loss, worst);
}

}  // namespace
}  // namespace lsf::det
