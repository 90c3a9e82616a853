// The stage observer and the two-stage API (detectors/stage_observer.h, detectors/two_stage.h) on
// the tiny SECOND-IoU: the stages each detector reports, predict unchanged by an observer, the
// API's pieces composed (trunk -> proposals -> sample_rois -> pool_roi_features ->
// roi_embeddings) bit-equal to the taps of the detector's own forward in eval and train mode,
// the ROI sampling stream, the float64 gradient check of the ROI grid pooling into the BEV map,
// and the gradient from pool_roi_features(detach_bev = false) reaching the BEV backbone.
#include <gtest/gtest.h>

#include <map>
#include <string>

#include "../test_util.h"
#include "detectors/config/config.h"
#include "detectors/detector.h"
#include "detectors/roi_heads/roi_grid_pool.h"
#include "detectors/two_stage.h"
#include "nn/param_store.h"
#include "tests/detectors/sim_fixture.h"

using namespace lsf;
using namespace lsf::det;

namespace {

const std::string kCfgs = std::string(LSF_SOURCE_DIR) + "/data/cfgs/";

// A ground plane and one car-sized cluster with its box, processed for train or test.
Batch one_frame(const DetectorConfig& c, bool training) {
    Batch b;
    b.frames.push_back(det::test::one_car_frame(c, training));
    return b;
}

// Keeps every tap (tensor handles) and the ROIs of each stage, and the stage order.
struct Capture : StageObserver {
    std::vector<std::string> begun, ended;
    std::map<std::string, Tensor> taps;
    std::map<std::string, Rois> rois;
    void on_stage_begin(const char* stage) override { begun.push_back(stage); }
    void on_stage_end(const char* stage, const StageTap& tap) override {
        ended.push_back(stage);
        for (const auto& [name, t] : tap.tensors) taps[name] = *t;
        if (tap.rois) rois[stage] = *tap.rois;
    }
};

void expect_same_bits(const Tensor& a, const Tensor& b, const std::string& what) {
    ASSERT_TRUE(a.defined() && b.defined()) << what;
    ASSERT_EQ(a.shape(), b.shape()) << what;
    EXPECT_EQ(a.to_vector<float>(), b.to_vector<float>()) << what;
}

void expect_same_rois(const Rois& a, const Rois& b, const std::string& what) {
    EXPECT_EQ(a.batch, b.batch) << what;
    EXPECT_EQ(a.num_rois, b.num_rois) << what;
    EXPECT_EQ(a.boxes, b.boxes) << what;
    EXPECT_EQ(a.scores, b.scores) << what;
    EXPECT_EQ(a.labels, b.labels) << what;
    EXPECT_EQ(a.count, b.count) << what;
}

DetectorConfig tiny_iou(bool no_dropout = false) {
    DetectorConfig c = load_config(kCfgs + "sim/second_iou_tiny.yaml");
    std::vector<std::string> o = {"MODEL.ROI_HEAD.TARGET_CONFIG.ROI_PER_IMAGE=32",
                                  "MODEL.ROI_HEAD.NMS_CONFIG.TRAIN.NMS_POST_MAXSIZE=64"};
    if (no_dropout) o.push_back("MODEL.ROI_HEAD.DP_RATIO=0");
    apply_overrides(c, o);
    return c;
}

}  // namespace

TEST(StageObserver, StagesOfEachDetectorInOrder) {
    const std::vector<std::string> rpn = {"vfe", "backbone_3d", "map_to_bev", "backbone_2d", "dense_head"};
    auto with = [&](std::vector<std::string> v, std::initializer_list<const char*> more) {
        v.insert(v.end(), more.begin(), more.end());
        return v;
    };
    DetectorConfig second = load_config(kCfgs + "sim/second.yaml");
    apply_overrides(second, {"DATA_CONFIG.POINT_CLOUD_RANGE=0,-12.8,-3,25.6,12.8,1",
                             "MODEL.BACKBONE_3D.NUM_FILTERS=4,8,16,16,32", "MODEL.MAP_TO_BEV.NUM_BEV_FEATURES=64",
                             "MODEL.BACKBONE_2D.LAYER_NUMS=1,1", "MODEL.BACKBONE_2D.NUM_FILTERS=16,32",
                             "MODEL.BACKBONE_2D.NUM_UPSAMPLE_FILTERS=32,32"});
    struct Case {
        DetectorConfig cfg;
        std::vector<std::string> predict, train;
        bool two_stage;
    };
    const std::vector<Case> cases = {
        {second, with(rpn, {"post_processing"}), with(rpn, {"loss"}), false},
        {tiny_iou(), with(rpn, {"proposal_layer", "roi_head", "post_processing"}),
         with(rpn, {"proposal_layer", "roi_sampling", "roi_head", "loss"}), true}};
    for (const Case& k : cases) {
        Rng rng(3);
        std::unique_ptr<Detector3D> det = build_detector(k.cfg, rng);
        EXPECT_EQ(det->two_stage() != nullptr, k.two_stage) << k.cfg.model.name;
        det->module().eval();
        const Batch test = one_frame(k.cfg, false);
        Capture cap;
        StageTimer timer;
        const std::vector<Detections> plain = det->predict(test), seen = det->predict(test, &cap);
        det->predict(test, &timer);
        EXPECT_EQ(cap.begun, k.predict) << k.cfg.model.name;
        EXPECT_EQ(cap.ended, k.predict) << k.cfg.model.name;
        ASSERT_EQ(timer.stages().size(), k.predict.size());
        for (size_t s = 0; s < k.predict.size(); ++s) EXPECT_EQ(timer.stages()[s].first, k.predict[s]);
        EXPECT_GT(timer.total(), 0.0);
        // The observer changes nothing: the same detections, bit for bit.
        ASSERT_EQ(plain.size(), 1u);
        ASSERT_EQ(seen.size(), 1u);
        EXPECT_EQ(plain[0].scores, seen[0].scores) << k.cfg.model.name;
        EXPECT_EQ(plain[0].labels, seen[0].labels) << k.cfg.model.name;
        ASSERT_EQ(plain[0].boxes.size(), seen[0].boxes.size());
        for (size_t i = 0; i < plain[0].boxes.size(); ++i) EXPECT_EQ(plain[0].boxes[i].x, seen[0].boxes[i].x);
        for (const char* tap : {"voxel_features", "x_conv1", "x_conv4", "spatial_features", "spatial_features_2d",
                                "cls_preds", "box_preds"})
            EXPECT_TRUE(cap.taps.count(tap)) << k.cfg.model.name << " has no tap " << tap;
        det->module().train();
        Capture tr;
        const LossTerms l = det->training_loss(one_frame(k.cfg, true), &tr);
        EXPECT_EQ(tr.ended, k.train) << k.cfg.model.name;
        ASSERT_TRUE(tr.taps.count("loss"));
        EXPECT_EQ(tr.taps["loss"].item(), l.total.item());
        EXPECT_TRUE(tr.taps["spatial_features_2d"].requires_grad());  // the training graph, not a copy
    }
}

TEST(TwoStage, PiecesComposeToTheEvalForward) {
    const DetectorConfig c = tiny_iou();
    Rng rng(4);
    std::unique_ptr<Detector3D> det = build_detector(c, rng);
    TwoStageDetector* ts = det->two_stage();
    ASSERT_NE(ts, nullptr);
    det->module().eval();
    const Batch b = one_frame(c, false);
    Capture cap;
    det->predict(b, &cap);
    NoGradGuard ng;
    const TrunkOutput t = ts->trunk(b);
    expect_same_bits(t.bev(), cap.taps.at("spatial_features_2d"), "spatial_features_2d");
    expect_same_bits(t.rpn.rpn.cls_preds, cap.taps.at("cls_preds"), "cls_preds");
    const Rois p = ts->proposals(t, ProposalMode::test);
    EXPECT_EQ(p.num_rois, 100);  // TEST NMS_POST_MAXSIZE
    expect_same_rois(p, cap.rois.at("proposal_layer"), "proposals");
    expect_same_rois(p, cap.rois.at("roi_head"), "scored ROIs");
    const Tensor pooled = ts->pool_roi_features(t, p, true);
    const Tensor& ref_pooled = cap.taps.at("pooled_features");  // (B * R, C, 7, 7)
    EXPECT_EQ(pooled.shape(), (Shape{100, ref_pooled.numel() / 100}));
    expect_same_bits(pooled, reshape(ref_pooled, pooled.shape()), "pooled ROI features");
    expect_same_bits(ts->pool_roi_features(t, p, false), pooled, "pooled from the non-detached map");
    const Tensor e = ts->roi_embeddings(pooled);
    EXPECT_EQ(e.shape(), (Shape{100, int64_t(c.model.roi_head->shared_fc.back())}));
    expect_same_bits(e, cap.taps.at("shared_features"), "ROI embeddings");
}

TEST(TwoStage, PiecesComposeToTheTrainingForwardWithTheSamplerStream) {
    const DetectorConfig c = tiny_iou(/*no_dropout=*/true);  // dropout would draw new masks per call
    Rng rng(5);
    std::unique_ptr<Detector3D> det = build_detector(c, rng);
    TwoStageDetector* ts = det->two_stage();
    ASSERT_NE(ts, nullptr);
    det->module().train();
    const Batch b = one_frame(c, true);
    Rng stream = ts->roi_sampler_rng();  // a copy of the detector's sampling stream before the step
    Capture cap;
    det->training_loss(b, &cap);
    EXPECT_NE(ts->roi_sampler_rng().state(), stream.state());  // the step drew its ROIs from it

    const TrunkOutput t = ts->trunk(b);
    expect_same_bits(t.bev(), cap.taps.at("spatial_features_2d"), "spatial_features_2d (train)");
    const Rois p = ts->proposals(t, ProposalMode::train);
    EXPECT_EQ(p.num_rois, 64);  // TRAIN NMS_POST_MAXSIZE
    expect_same_rois(p, cap.rois.at("proposal_layer"), "TRAIN proposals");
    const RoiTargets s = ts->sample_rois(p, b.gt(), stream);
    EXPECT_EQ(s.rois.num_rois, 32);  // ROI_PER_IMAGE
    EXPECT_EQ(stream.state(), ts->roi_sampler_rng().state());  // the same draws from the copy
    expect_same_rois(s.rois, cap.rois.at("roi_sampling"), "sampled ROIs");
    const Tensor pooled = ts->pool_roi_features(t, s.rois, true);
    EXPECT_FALSE(pooled.requires_grad());
    expect_same_bits(pooled, reshape(cap.taps.at("pooled_features"), pooled.shape()), "pooled (train)");
    expect_same_bits(ts->roi_embeddings(pooled), cap.taps.at("shared_features"), "embeddings (train)");
}

TEST(TwoStage, PoolingOnTheNonDetachedMapReachesTheBevBackbone) {
    const DetectorConfig c = tiny_iou();
    Rng rng(6);
    std::unique_ptr<Detector3D> det = build_detector(c, rng);
    nn::ParamStore store(det->module());
    TwoStageDetector* ts = det->two_stage();
    det->module().train();
    const Batch b = one_frame(c, true);
    const TrunkOutput t = ts->trunk(b);
    const Rois p = ts->proposals(t, ProposalMode::train);
    auto bev_grad_norm = [&](bool detach) {
        det->module().zero_grad();
        const Tensor pooled = ts->pool_roi_features(t, p, detach);
        if (!pooled.requires_grad()) return 0.0;
        lsf::backward(sum(mul(pooled, lsf::test::randn(pooled.shape(), 7, DType::f32))));
        double n = 0;
        for (const nn::NamedTensor& q : det->module().named_parameters())
            if (q.name.rfind("backbone_2d.", 0) == 0 && q.tensor.grad().defined())
                for (float g : q.tensor.grad().to_vector<float>()) n += double(g) * g;
        return n;
    };
    EXPECT_EQ(bev_grad_norm(true), 0.0);
    EXPECT_GT(bev_grad_norm(false), 0.0);
}

TEST(RoiGridPool, GradientIntoTheMapMatchesFiniteDifferences) {
    // Rotated, partly outside, and two frames: d(sum(probe * pool(map)))/d map in float64.
    const sparse::GridInfo g = sparse::make_grid_info({0, -1.6, -3, 2.8, 1.6, 1}, {0.1, 0.1, 0.1}, 4);  // 0.4 m pixels
    Rois r;
    r.batch = 2;
    r.num_rois = 2;
    r.boxes = {1.0f, 0.1f, 0, 1.3f, 0.7f, 1, 0.4f,   0.2f, -1.5f, 0, 0.9f, 1.1f, 1, -1.1f,
               2.1f, 0.6f, 0, 0.8f, 1.4f, 1, 2.0f,   1.5f, -0.3f, 0, 1.7f, 0.9f, 1, 0.0f};
    r.scores.assign(4, 0.f);
    r.labels.assign(4, 1);
    r.count = {2, 2};
    ASSERT_EQ(r.boxes.size(), size_t(r.batch * r.num_rois * 7));
    lsf::test::gradcheck(
        "bev_roi_grid_pool", [&](const std::vector<Tensor>& v) { return bev_roi_grid_pool(v[0], r, g, 3); },
        {lsf::test::randn({2, 3, 8, 7}, 11)});
}
