// GERA with a PV-RCNN backbone (docs/lsf.md, "GERA on PV-RCNN"; 3DOD-LSF pvrcnn_head.py): the
// teacher's and the student's embeddings of the shared ROIs are PVRCNNHead's shared_fc_layer on the
// RoI-grid pooling of the scored keypoints; the loss is positive and its gradient reaches the
// student's ROI head, VSA, point head and 3-D backbone and never the frozen teacher; the hook of the
// LSF step reads the same keypoints (point_features_scored); a stage-2 run of det::train_model on a
// shrunk sim/pv_rcnn.yaml logs finite FCA and GERA terms with lsf_loss = loss + FCA + 5 GERA, and
// GERA's weight changes the student after one step while the first step's L_det does not move;
// DETACH_BEV: False is refused for PV-RCNN. No new op: GERA and the RoI-grid pooling are composites
// of checked ops (tests/lsf/test_gera.cpp, tests/point).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <sstream>

#include "detectors/config/config.h"
#include "detectors/detector.h"
#include "detectors/lsf/gera.h"
#include "detectors/lsf/lsf_trainer.h"
#include "detectors/lsf/teacher.h"
#include "detectors/train_utils/train_utils.h"
#include "detectors/two_stage.h"
#include "lib/autograd/autograd.h"
#include "lib/io/io_util.h"
#include "lib/sim/simulator.h"
#include "nn/checkpoint.h"
#include "tests/detectors/sim_fixture.h"
#include "tests/test_util.h"

using namespace lsf;
using namespace lsf::det;
namespace fs = std::filesystem;

namespace {

// sim/pv_rcnn.yaml shrunk as tests/detectors/test_pv_rcnn.cpp does (128 keypoints, 16 ROIs per frame).
DetectorConfig tiny_pv() {
    DetectorConfig c = load_config(det::test::cfg_path("sim/pv_rcnn.yaml"));
    apply_overrides(c, {"DATA_CONFIG.POINT_CLOUD_RANGE=0,-12.8,-3,25.6,12.8,1", "MODEL.PFE.NUM_KEYPOINTS=128",
                        "MODEL.BACKBONE_2D.LAYER_NUMS=1,1", "MODEL.ROI_HEAD.TARGET_CONFIG.ROI_PER_IMAGE=16",
                        "MODEL.ROI_HEAD.NMS_CONFIG.TRAIN.NMS_POST_MAXSIZE=32",
                        "MODEL.ROI_HEAD.NMS_CONFIG.TEST.NMS_POST_MAXSIZE=16", "MODEL.ROI_HEAD.DP_RATIO=0",
                        "OPTIMIZATION.BATCH_SIZE_PER_GPU=1",
                        "DATA_CONFIG.DATA_AUGMENTOR.DISABLE_AUG_LIST=gt_sampling,random_world_flip,"
                        "random_world_rotation,random_world_scaling"});
    return c;
}

DetectorConfig with_lsf(DetectorConfig c, double alpha, double beta) {
    c.lsf = LsfConfig{};
    c.lsf->candidates = {"64", "32"};
    c.lsf->selection = "random";
    c.lsf->fca.weight = alpha;
    c.lsf->gera.weight = beta;
    validate_config(c);
    return c;
}

double abs_sum(const Tensor& g) {
    double n = 0;
    if (!g.defined()) return 0;
    for (float v : g.to_vector<float>()) n += std::abs(v);
    return n;
}

// The student keeps the keypoint taps its hook reads.
struct KeypointTaps : StageObserver {
    Tensor coords, scored;
    void on_stage_end(const char* stage, const StageTap& tap) override {
        if (std::string(stage) == "pfe") coords = *tap.find("point_coords");
        if (std::string(stage) == "point_head") scored = *tap.find("point_features_scored");
    }
};

}  // namespace

TEST(GeraPvRcnn, SharedRoiEmbeddingsLossAndGradient) {
    const DetectorConfig c = tiny_pv();
    Rng r1(1), r2(2);
    std::unique_ptr<Detector3D> teacher = build_detector(c, r1), student = build_detector(c, r2);
    freeze_teacher(teacher->module());
    TwoStageDetector &tt = *teacher->two_stage(), &st = *student->two_stage();
    Batch b;
    b.frames.push_back(det::test::one_car_frame(c, true));

    Rois shared;
    Tensor emb_t;
    {
        NoGradGuard ng;
        const TrunkOutput t = tt.trunk(b);
        Rng sampler(5);
        shared = tt.sample_rois(tt.proposals(t, ProposalMode::train), b.gt(), sampler).rois;
        emb_t = tt.roi_embeddings(tt.roi_head_features(t, shared));
    }
    ASSERT_EQ(shared.batch, 1);
    ASSERT_EQ(shared.num_rois, 16);
    ASSERT_EQ(shared.count[0], 16);
    EXPECT_EQ(emb_t.shape(), (Shape{16, 128}));  // SHARED_FC [128, 128] of sim/pv_rcnn.yaml
    EXPECT_FALSE(emb_t.requires_grad());

    student->module().train();
    KeypointTaps taps;
    const TrunkOutput ts = st.trunk(b, &taps);
    // the hook's inputs are the trunk's: the keypoints and point_features * point_cls_scores
    ASSERT_TRUE(taps.coords.defined() && taps.scored.defined());
    EXPECT_EQ(taps.coords.to_vector<float>(), ts.point_coords.to_vector<float>());
    EXPECT_EQ(taps.scored.to_vector<float>(), ts.point_features.to_vector<float>());
    const Tensor emb_s = st.roi_embeddings(st.roi_head_features(ts, shared));
    EXPECT_EQ(emb_s.shape(), emb_t.shape());
    // The two networks differ, so do their graphs: the loss is positive and finite.
    const Tensor g = gera_loss(emb_s, emb_t, shared);
    ASSERT_TRUE(std::isfinite(g.item()));
    EXPECT_GT(g.item(), 0.0);
    // The same embeddings twice give the loss's floor (KL of a graph against itself, T fixed), lower.
    const Tensor g0 = gera_loss(emb_s.detach(), emb_s.detach(), shared);
    EXPECT_LT(g0.item(), g.item());

    backward(g);
    std::map<std::string, Tensor> p;
    for (const nn::NamedTensor& t : student->module().named_parameters()) p[t.name] = t.tensor;
    // 3DOD-LSF: no detach in PV-RCNN, GERA reaches the ROI head's pooling, VSA, the point head and
    // the 3-D backbone; nothing reaches backbone_2d or the dense head (VSA's 'bev' source is
    // spatial_features, before backbone_2d).
    for (const char* k : {"roi_head.shared_fc_layer.0.weight", "roi_head.roi_grid_pool_layer.mlps.0.0.weight",
                          "pfe.vsa_point_feature_fusion.0.weight", "pfe.SA_layers.0.mlps.0.0.weight",
                          "pfe.SA_rawpoints.mlps.1.0.weight", "point_head.cls_layers.0.weight",
                          "backbone_3d.conv_input.0.weight", "backbone_3d.conv4.0.0.weight"}) {
        ASSERT_TRUE(p.count(k)) << k;
        EXPECT_GT(abs_sum(p[k].grad()), 0.0) << "GERA does not reach " << k;
    }
    EXPECT_EQ(abs_sum(p.at("dense_head.conv_cls.weight").grad()), 0.0);
    EXPECT_EQ(abs_sum(p.at("backbone_2d.blocks.0.1.weight").grad()), 0.0);
    EXPECT_EQ(abs_sum(p.at("roi_head.cls_layers.0.weight").grad()), 0.0);  // embeddings come before cls / reg
    for (const nn::NamedTensor& t : teacher->module().named_parameters())
        EXPECT_FALSE(t.tensor.grad().defined() && abs_sum(t.tensor.grad()) > 0) << "teacher " << t.name;
}

class LsfPvRcnn : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        sim::SimProfile p;
        p.sensor.beams = 64;
        p.sensor.points_per_beam = 512;
        p.scene.label_max_range = 22;
        p.scene.label_fov_deg = {-60, 60};
        p.scene.classes = {sim::default_class("Car")};
        p.scene.classes[0].count = {3, 4};
        root_ = det::test::write_sim_root("lsf_pv", p, 23, 3);  // 3 steps: OneCycle needs a warm-up step
        TrainOptions o = options(root_ + "/source");
        source_ = train_model(tiny_pv(), o).last_checkpoint;  // the teacher: one plain epoch
    }
    static void TearDownTestSuite() { fs::remove_all(root_); }
    static TrainOptions options(const std::string& out) {
        TrainOptions o;
        o.data_root = root_;
        o.out_dir = out;
        o.epochs = 1;
        o.batch_size = 1;
        o.keep_last = 1;
        return o;
    }
    // Stage 2 from the source checkpoint (teacher and student): metrics.csv rows as name -> value.
    static std::vector<std::map<std::string, double>> stage2(const std::string& tag, double alpha, double beta,
                                                             std::string* ckpt) {
        LsfTrainOptions lo;
        lo.teacher_ckpt = source_;
        TrainOptions o = options(root_ + "/" + tag);
        o.pretrained_model = source_;
        o.step = lsf_step_factory(lo);
        *ckpt = train_model(with_lsf(tiny_pv(), alpha, beta), o).last_checkpoint;
        const std::vector<std::string> lines = split_lines(read_file_text(root_ + "/" + tag + "/metrics.csv"));
        std::vector<std::string> head;
        std::vector<std::map<std::string, double>> rows;
        for (size_t i = 0; i < lines.size(); ++i) {
            std::stringstream ss(lines[i]);
            std::map<std::string, double> row;
            size_t k = 0;
            for (std::string cell; std::getline(ss, cell, ','); ++k) {
                if (i == 0) head.push_back(cell);
                else if (k < head.size()) row[head[k]] = std::stod(cell);
            }
            if (i > 0) rows.push_back(row);
        }
        return rows;
    }
    static std::string root_, source_;
};
std::string LsfPvRcnn::root_, LsfPvRcnn::source_;

TEST_F(LsfPvRcnn, StageTwoWithFcaAndGera) {
    std::string ckpt;
    const auto rows = stage2("s2", 1.0, 5.0, &ckpt);
    ASSERT_EQ(rows.size(), 3u);  // 3 frames, batch 1, 1 epoch
    for (const auto& r : rows) {
        for (const char* k : {"loss", "point_loss_cls", "rcnn_loss", "lsf_fca", "lsf_gera", "lsf_loss"}) {
            ASSERT_TRUE(r.count(k)) << k;
            EXPECT_TRUE(std::isfinite(r.at(k))) << k;
        }
        EXPECT_GT(r.at("lsf_fca"), 0.0);
        EXPECT_GT(r.at("lsf_gera"), 0.0);
        EXPECT_NEAR(r.at("lsf_loss"), r.at("loss") + r.at("lsf_fca") + 5 * r.at("lsf_gera"),
                    1e-4 * (1 + std::fabs(r.at("lsf_loss"))));
    }
}

TEST_F(LsfPvRcnn, GeraWeightMovesTheStudentNotItsFirstDetectionLoss) {
    std::string c5, c50;
    const auto a = stage2("g5", 0.0, 5.0, &c5), b = stage2("g50", 0.0, 50.0, &c50);
    ASSERT_EQ(a.size(), 3u);
    ASSERT_EQ(b.size(), 3u);
    // Step 1: the same L_det and GERA (the shared ROIs' pooling before the ROI head does not change
    // the student's own training-mode outputs); only the weight of GERA differs.
    EXPECT_EQ(a[0].at("loss"), b[0].at("loss"));
    EXPECT_EQ(a[0].at("lsf_gera"), b[0].at("lsf_gera"));
    EXPECT_NEAR(b[0].at("lsf_loss") - b[0].at("loss"), 10 * (a[0].at("lsf_loss") - a[0].at("loss")),
                1e-3 * (1 + b[0].at("lsf_loss")));
    // After it the students differ, in VSA and the point head too: GERA's gradient reached them.
    const nn::CheckpointData ca = nn::checkpoint_read(c5), cb = nn::checkpoint_read(c50);
    for (const char* k : {"model_state/pfe.vsa_point_feature_fusion.0.weight", "model_state/point_head.cls_layers.0.weight",
                          "model_state/roi_head.shared_fc_layer.0.weight"}) {
        const Tensor* x = ca.find_tensor(k);
        const Tensor* y = cb.find_tensor(k);
        ASSERT_TRUE(x && y) << k;
        EXPECT_NE(x->to_vector<float>(), y->to_vector<float>()) << k;
    }
}

TEST_F(LsfPvRcnn, DetachBevFalseIsRefused) {
    DetectorConfig c = with_lsf(tiny_pv(), 0.0, 5.0);
    c.lsf->gera.detach_bev = false;
    LsfTrainOptions lo;
    lo.teacher_ckpt = source_;
    TrainOptions o = options(root_ + "/detach");
    o.step = lsf_step_factory(lo);
    const std::string e = lsf::test::error_of([&] { train_model(c, o); });
    EXPECT_NE(e.find("DETACH_BEV"), std::string::npos) << e;
    EXPECT_NE(e.find("PVRCNN"), std::string::npos) << e;
}
