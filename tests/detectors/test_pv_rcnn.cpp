// The PVRCNN composition (detectors/pv_rcnn.h) on a shrunk sim/pv_rcnn.yaml: MODEL.NAME chooses it,
// the stages it reports in training and inference, OpenPCDet's child names and the parameter counts
// of the LSF KITTI PV-RCNN (docs/detectors.md), a training step whose loss has every term and whose
// gradient reaches every part, the two-stage API (trunk -> proposals -> roi_head_features ->
// roi_embeddings) equal to the eval forward bit for bit, FCA's BEV pooling, and the clear error when
// roi_embeddings is handed BEV-pooled features.
#include <gtest/gtest.h>

#include <map>

#include "detectors/config/config.h"
#include "detectors/detector.h"
#include "detectors/pv_rcnn.h"
#include "tests/detectors/sim_fixture.h"
#include "tests/test_util.h"

using namespace lsf;
using namespace lsf::det;

namespace {

DetectorConfig tiny_pv() {
    DetectorConfig c = load_config(det::test::cfg_path("sim/pv_rcnn.yaml"));
    apply_overrides(c, {"DATA_CONFIG.POINT_CLOUD_RANGE=0,-12.8,-3,25.6,12.8,1", "MODEL.PFE.NUM_KEYPOINTS=128",
                        "MODEL.BACKBONE_2D.LAYER_NUMS=1,1", "MODEL.ROI_HEAD.TARGET_CONFIG.ROI_PER_IMAGE=16",
                        "MODEL.ROI_HEAD.NMS_CONFIG.TRAIN.NMS_POST_MAXSIZE=32",
                        "MODEL.ROI_HEAD.NMS_CONFIG.TEST.NMS_POST_MAXSIZE=16", "MODEL.ROI_HEAD.DP_RATIO=0"});
    return c;
}

Batch one_frame(const DetectorConfig& c, bool training) {
    Batch b;
    b.frames.push_back(det::test::one_car_frame(c, training));
    return b;
}

struct Capture : StageObserver {
    std::vector<std::string> ended;
    std::map<std::string, Tensor> taps;
    void on_stage_begin(const char*) override {}
    void on_stage_end(const char* stage, const StageTap& tap) override {
        ended.push_back(stage);
        for (const auto& [name, t] : tap.tensors) taps[name] = *t;
    }
};

}  // namespace

TEST(PVRCNN, ChildNamesAndParameterCountsOfTheLsfKittiModel) {
    DetectorConfig c = load_config(det::test::cfg_path("kitti_models/pv_rcnn.yaml"));
    apply_overrides(c, {"DATA_CONFIG.POINT_FEATURE_ENCODING.used_feature_list=x,y,z"});  // the LSF points
    Rng rng(1);
    std::unique_ptr<Detector3D> det = build_detector(c, rng);
    ASSERT_NE(det->two_stage(), nullptr);
    nn::Module& m = det->module();
    EXPECT_EQ(m.type_name(), "PVRCNN");
    EXPECT_EQ(m.child("backbone_3d").num_parameters(), 711440);
    EXPECT_EQ(m.child("backbone_2d").num_parameters(), 4576768);
    EXPECT_EQ(m.child("pfe").num_parameters(), 123264);
    EXPECT_EQ(m.child("point_head").num_parameters(), 230657);
    EXPECT_EQ(m.child("roi_head").num_parameters(), 7436168);
    std::vector<std::string> children;
    for (const auto& [name, child] : m.children()) children.push_back(name);
    EXPECT_EQ(children, (std::vector<std::string>{"vfe", "backbone_3d", "map_to_bev_module", "backbone_2d",
                                                  "dense_head", "pfe", "point_head", "roi_head"}));
}

TEST(PVRCNN, TrainingStepAndInferenceStages) {
    const DetectorConfig c = tiny_pv();
    Rng rng(3);
    std::unique_ptr<Detector3D> det = build_detector(c, rng);
    det->module().train();
    Capture tr;
    const LossTerms l = det->training_loss(one_frame(c, true), &tr);
    EXPECT_EQ(tr.ended, (std::vector<std::string>{"vfe", "backbone_3d", "map_to_bev", "backbone_2d", "dense_head",
                                                  "pfe", "point_head", "proposal_layer", "roi_sampling", "roi_head",
                                                  "loss"}));
    std::map<std::string, double> terms(l.terms.begin(), l.terms.end());
    for (const char* k : {"rpn_loss", "point_loss_cls", "rcnn_loss_cls", "rcnn_loss_reg", "rcnn_loss_corner",
                          "rcnn_loss", "loss"}) {
        ASSERT_TRUE(terms.count(k)) << k;
        EXPECT_TRUE(std::isfinite(terms[k])) << k;
    }
    EXPECT_GT(terms["point_loss_cls"], 0.0);
    EXPECT_NEAR(terms["loss"], terms["rpn_loss"] + terms["point_loss_cls"] + terms["rcnn_loss"],
                1e-5 * std::abs(terms["loss"]));
    EXPECT_EQ(tr.taps.at("point_coords").shape(), (Shape{128, 4}));
    EXPECT_EQ(tr.taps.at("point_features").shape(), (Shape{128, 64}));
    backward(l.total);
    std::map<std::string, Tensor> p;
    for (const nn::NamedTensor& t : det->module().named_parameters()) p[t.name] = t.tensor;
    for (const char* k : {"pfe.vsa_point_feature_fusion.0.weight", "pfe.SA_layers.0.mlps.0.0.weight",
                          "pfe.SA_rawpoints.mlps.1.0.weight", "point_head.cls_layers.0.weight",
                          "roi_head.shared_fc_layer.0.weight", "backbone_3d.conv_input.0.weight",
                          "backbone_2d.blocks.0.1.weight", "dense_head.conv_cls.weight"}) {
        ASSERT_TRUE(p.count(k)) << k;
        const Tensor& g = p[k].grad();
        ASSERT_TRUE(g.defined()) << k;
        double n = 0;
        for (float v : g.to_vector<float>()) n += std::abs(v);
        EXPECT_GT(n, 0.0) << "no gradient reaches " << k;
    }

    det->module().eval();
    Capture ev;
    const std::vector<Detections> d = det->predict(one_frame(c, false), &ev);
    EXPECT_EQ(ev.ended, (std::vector<std::string>{"vfe", "backbone_3d", "map_to_bev", "backbone_2d", "dense_head",
                                                  "pfe", "point_head", "proposal_layer", "roi_head",
                                                  "post_processing"}));
    EXPECT_EQ(d.size(), 1u);
}

TEST(PVRCNN, TwoStagePiecesComposeToTheEvalForward) {
    const DetectorConfig c = tiny_pv();
    Rng rng(4);
    std::unique_ptr<Detector3D> det = build_detector(c, rng);
    TwoStageDetector* ts = det->two_stage();
    det->module().eval();
    const Batch b = one_frame(c, false);
    Capture cap;
    det->predict(b, &cap);
    NoGradGuard ng;
    const TrunkOutput t = ts->trunk(b);
    ASSERT_TRUE(t.keypoints && t.point_head);
    EXPECT_EQ(t.keypoints->point_features.to_vector<float>(), cap.taps.at("point_features").to_vector<float>());
    const Rois r = ts->proposals(t, ProposalMode::test);
    const Tensor emb = ts->roi_embeddings(ts->roi_head_features(t, r));
    EXPECT_EQ(emb.to_vector<float>(), cap.taps.at("shared_features").to_vector<float>());
    const Tensor fca = ts->pool_roi_features(t, r, true);  // FCA: 7 x 7 of spatial_features_2d
    EXPECT_EQ(fca.shape(), (Shape{r.batch * r.num_rois, 256 * 49}));
    const std::string e = lsf::test::error_of([&] { ts->roi_embeddings(fca); });
    EXPECT_NE(e.find("roi_head_features"), std::string::npos) << e;
}
