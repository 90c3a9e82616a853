// build_detector and the SECONDNet / SECONDNetIoU adapters (see detector.h).
#include "detectors/detector.h"

#include "detectors/config/config.h"
#include "detectors/pv_rcnn.h"
#include "detectors/second_net_iou.h"
#include "nn/checkpoint.h"
#include "lib/autograd/autograd.h"

namespace lsf::det {
namespace {

void add_rpn_terms(const RpnLoss& l, LossTerms* t) {
    t->terms.push_back({"rpn_loss_cls", l.cls.item()});
    t->terms.push_back({"rpn_loss_loc", l.loc.item()});
    t->terms.push_back({"rpn_loss_dir", l.dir.item()});
    t->terms.push_back({"rpn_loss", l.total.item()});
}

// Post-processing as the last stage of predict.
template <class Net, class Out> std::vector<Detections> post_process_stage(const Net& net, const Out& o,
                                                                           StageObserver* obs) {
    begin_stage(obs, "post_processing");
    std::vector<Detections> d = net.post_processing(o);
    end_stage(obs, "post_processing");
    return d;
}

// What SECONDNet's and SECONDNetIoU's adapters share: the module, the precisions and int8 (the
// calibration: f32 predicts while the BEV backbone records its activation ranges).
template <class Net> class SecondFamilyAdapter : public Detector3D {
public:
    SecondFamilyAdapter(const DetectorConfig& cfg, Rng& rng) : net_(cfg, rng) {}
    nn::Module& module() override { return net_; }
    void set_inference_precision(nn::Precision p) override { net_.set_inference_precision(p); }
    nn::Precision inference_precision() const override { return net_.inference_precision(); }
    void set_train_precision(nn::Precision p) override { net_.set_train_precision(p); }
    nn::Precision train_precision() const override { return net_.train_precision(); }

    void calibrate_int8(const std::vector<const Batch*>& batches) override {
        LSF_CHECK(!batches.empty(), "int8 calibration: no frames");
        const nn::Precision p = net_.inference_precision();
        net_.set_inference_precision(nn::Precision::f32);
        nn::Int8Pyramid& q = net_.backbone_2d().int8();
        q.begin_calibration();
        try {
            for (const Batch* b : batches) predict(*b);
        } catch (...) {
            q.end_calibration();
            throw;
        }
        q.end_calibration();
        q.set_calibration(nn::Int8Calibration(q.calibration()), "BaseBEVBackbone");
        if (p != nn::Precision::f32) net_.set_inference_precision(p);
    }
    const nn::Int8Calibration* int8_calibration() const override {
        const nn::Int8Pyramid& q = net_.backbone_2d().int8();
        return q.calibration().frames > 0 && !q.calibrating() ? &q.calibration() : nullptr;
    }
    void set_int8_calibration(const nn::Int8Calibration& c) override {
        LSF_CHECK(c.act_max.size() == net_.backbone_2d().int8_ranges(),
                  "int8 calibration: %zu ranges, this model's BaseBEVBackbone takes %zu", c.act_max.size(),
                  net_.backbone_2d().int8_ranges());
        net_.backbone_2d().int8().set_calibration(c, "BaseBEVBackbone");
    }

protected:
    Net net_;
};

class SECONDNetAdapter : public SecondFamilyAdapter<SECONDNet> {
public:
    using SecondFamilyAdapter::SecondFamilyAdapter;
    LossTerms training_loss(const Batch& b, StageObserver* obs) override {
        const SECONDNetOutput o = net_.forward(b.voxels(), obs);
        begin_stage(obs, "loss");
        const RpnLoss l = net_.loss(o, b.gt());
        LossTerms t{l.total, {}};
        add_rpn_terms(l, &t);
        end_stage(obs, "loss", {{"loss", &t.total}});
        return t;
    }
    std::vector<Detections> predict(const Batch& b, StageObserver* obs) override {
        LSF_CHECK(!net_.is_training(), "SECONDNet predict: call module().eval() first");
        NoGradGuard ng;
        return post_process_stage(net_, net_.forward(b.voxels(), obs), obs);
    }
};

class SECONDNetIoUAdapter : public SecondFamilyAdapter<SECONDNetIoU> {
public:
    using SecondFamilyAdapter::SecondFamilyAdapter;
    LossTerms training_loss(const Batch& b, StageObserver* obs) override {
        const std::vector<GtBoxes> gt = b.gt();
        const SECONDNetIoUOutput o = net_.forward_iou(b.voxels(), &gt, obs);
        begin_stage(obs, "loss");
        const SECONDNetIoULoss l = net_.loss(o, gt);
        LossTerms t{l.total, {}};
        add_rpn_terms(l.rpn, &t);
        t.terms.push_back({"rcnn_loss_iou", l.rcnn_iou.item()});
        t.terms.push_back({"loss", l.total.item()});
        end_stage(obs, "loss", {{"loss", &t.total}});
        return t;
    }
    std::vector<Detections> predict(const Batch& b, StageObserver* obs) override {
        LSF_CHECK(!net_.is_training(), "SECONDNetIoU predict: call module().eval() first");
        NoGradGuard ng;
        return post_process_stage(net_, net_.forward_iou(b.voxels(), nullptr, obs), obs);
    }
    std::vector<std::pair<std::string, Rng*>> rngs() override { return {{"roi_sampler", &net_.roi_sampler_rng()}}; }
    TwoStageDetector* two_stage() override { return &net_; }
};

class PVRCNNAdapter : public Detector3D {
public:
    PVRCNNAdapter(const DetectorConfig& cfg, Rng& rng) : net_(cfg, rng) {}
    nn::Module& module() override { return net_; }
    LossTerms training_loss(const Batch& b, StageObserver* obs) override {
        const std::vector<GtBoxes> gt = b.gt();
        const PVRCNNOutput o = net_.forward_pv(b, &gt, obs);
        begin_stage(obs, "loss");
        const PVRCNNLoss l = net_.loss(o, gt);
        LossTerms t{l.total, {}};
        add_rpn_terms(l.rpn, &t);
        t.terms.push_back({"point_loss_cls", l.point_loss_cls.item()});
        t.terms.push_back({"rcnn_loss_cls", l.rcnn.rcnn_loss_cls.item()});
        t.terms.push_back({"rcnn_loss_reg", l.rcnn.rcnn_loss_reg.item()});
        t.terms.push_back({"rcnn_loss_corner", l.rcnn.rcnn_loss_corner.item()});
        t.terms.push_back({"rcnn_loss", l.rcnn.total.item()});
        t.terms.push_back({"loss", l.total.item()});
        end_stage(obs, "loss", {{"loss", &t.total}});
        return t;
    }
    std::vector<Detections> predict(const Batch& b, StageObserver* obs) override {
        LSF_CHECK(!net_.is_training(), "PVRCNN predict: call module().eval() first");
        NoGradGuard ng;
        return post_process_stage(net_, net_.forward_pv(b, nullptr, obs), obs);
    }
    std::vector<std::pair<std::string, Rng*>> rngs() override { return {{"roi_sampler", &net_.roi_sampler_rng()}}; }
    TwoStageDetector* two_stage() override { return &net_; }

private:
    PVRCNN net_;
};

}  // namespace

namespace {
std::string config_text(const nn::CheckpointData& data) {
    const std::string* text = data.find_text("config");
    return text ? *text : std::string();
}
}  // namespace

std::string checkpoint_config_text(const std::string& ckpt_path) { return config_text(nn::checkpoint_read(ckpt_path)); }

LoadedDetector load_detector(const std::string& ckpt_path, const std::string& cfg_path,
                             const std::vector<std::string>& overrides) {
    nn::CheckpointData data;  // the file is read once, for its config (without --cfg) and its weights
    LoadedDetector l;
    if (!cfg_path.empty()) {
        l.cfg = load_config(cfg_path);
    } else {
        data = nn::checkpoint_read(ckpt_path);
        const std::string text = config_text(data);
        LSF_CHECK(!text.empty(), "%s: the checkpoint carries no config; pass --cfg", ckpt_path.c_str());
        l.cfg = load_config_string(text, ckpt_path + " (config)");
    }
    apply_overrides(l.cfg, overrides);
    validate_config(l.cfg);
    Rng rng(0);
    l.det = build_detector(l.cfg, rng);
    if (!cfg_path.empty()) data = nn::checkpoint_read(ckpt_path);
    nn::load_model_state(data, ckpt_path, l.det->module(), true);
    l.det->module().eval();
    return l;
}

std::unique_ptr<Detector3D> build_detector(const DetectorConfig& cfg, Rng& rng) {
    if (cfg.model.name == "SECONDNet") return std::make_unique<SECONDNetAdapter>(cfg, rng);
    if (cfg.model.name == "SECONDNetIoU") return std::make_unique<SECONDNetIoUAdapter>(cfg, rng);
    if (cfg.model.name == "PVRCNN") return std::make_unique<PVRCNNAdapter>(cfg, rng);
    throw Error(config_origin(cfg, "MODEL.NAME") + ": MODEL.NAME '" + cfg.model.name +
                "' is not implemented (SECONDNet, SECONDNetIoU, PVRCNN)");
}

}  // namespace lsf::det
