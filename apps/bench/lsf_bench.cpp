// run_lsf_bench: see lsf_bench.h.
#include "apps/bench/lsf_bench.h"

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <sstream>

#include "apps/bench/bench_util.h"
#include "detectors/config/config.h"
#include "detectors/datasets/dataset.h"
#include "detectors/detector.h"
#include "detectors/lsf/lsf_trainer.h"
#include "detectors/train_utils/train_utils.h"
#include "lib/autograd/autograd.h"
#include "lib/core/check.h"
#include "lib/core/clock.h"
#include "nn/checkpoint.h"
#include "nn/optim/build.h"
#include "nn/param_store.h"

namespace lsf::app {
namespace {

struct Parts {  // seconds per repetition
    std::vector<double> total, data, selection, teacher, forward, backward;
};

enum class Mode { plain, stage1, stage2 };

// One kind of step from fresh weights (Rng 0): a warm-up repetition, then reps timed ones.
Parts time_steps(const det::DetectorConfig& cfg, Mode mode, const std::string& root, int64_t frame, int reps,
                 const std::string& teacher) {
    Rng init(0);
    std::unique_ptr<det::Detector3D> model = det::build_detector(cfg, init);
    nn::ParamStore store(model->module());
    std::unique_ptr<nn::Optimizer> opt = nn::build_optimizer(store, cfg.optimization);
    const det::DetectionDataset data(cfg, root, true, kAllFrames);
    det::TrainOptions to;
    to.seed = 0;
    const det::StepContext ctx{cfg, to, data, *model};
    std::unique_ptr<det::LsfStep> step;
    if (mode != Mode::plain) step = std::make_unique<det::LsfStep>(ctx, det::LsfTrainOptions{teacher, {}});
    model->module().train();
    Parts p;
    for (int r = 0; r <= reps; ++r) {
        opt->zero_grad();
        const det::LsfStepTimes before = step ? step->times() : det::LsfStepTimes{};
        const double t0 = now_s();
        double t_data = 0;
        det::LossTerms l;
        if (step) {
            l = step->loss({frame}, 0, r).loss;
        } else {  // PlainStep's work, timed in its two parts
            det::Batch b;
            b.frames.push_back(data.get_item(frame, to.seed, 0));
            t_data = now_s() - t0;
            l = model->training_loss(b);
        }
        const double t1 = now_s();
        lsf::backward(l.total);
        nn::clip_grad_norm(store, cfg.optimization.grad_norm_clip);
        opt->step();
        if (step) step->after_update();
        const double t2 = now_s();
        if (r == 0) continue;  // warm-up
        p.total.push_back(t2 - t0);
        p.backward.push_back(t2 - t1);
        if (step) {
            const det::LsfStepTimes& a = step->times();
            p.data.push_back(a.data - before.data);
            p.selection.push_back(a.selection - before.selection);
            p.teacher.push_back(a.teacher - before.teacher);
            p.forward.push_back(a.student_forward - before.student_forward);
        } else {
            p.data.push_back(t_data);
            p.selection.push_back(0);
            p.teacher.push_back(0);
            p.forward.push_back(t1 - t0 - t_data);
        }
    }
    return p;
}

std::string cell(const std::vector<double>& v) {
    return strprintf("%7.0f %7.0f", 1e3 * bench::min_of(v), 1e3 * bench::median_of(v));
}

}  // namespace

int run_lsf_bench(const det::DetectorConfig& cfg_in, const std::string& root, const std::string& what, int64_t frame,
                  int reps, const std::string& candidates) {
    det::DetectorConfig plain = cfg_in;
    plain.lsf.reset();
    det::DetectorConfig s1 = cfg_in;
    if (!s1.lsf) s1.lsf = det::LsfConfig{};
    s1.lsf->candidates.clear();
    std::stringstream ss(candidates);
    for (std::string c; std::getline(ss, c, ',');) s1.lsf->candidates.push_back(c);
    s1.lsf->selection = "confidence";
    det::DetectorConfig s2 = s1;
    s1.lsf->fca.weight = s1.lsf->gera.weight = 0;
    if (s2.lsf->fca.weight == 0 && s2.lsf->gera.weight == 0) s2.lsf->fca.weight = 1, s2.lsf->gera.weight = 5;
    for (det::DetectorConfig* c : {&plain, &s1, &s2}) det::validate_config(*c);
    // the teacher: the same initial weights, written once
    const std::string teacher = "/tmp/lsf_bench_teacher." + std::to_string(getpid()) + ".lsf";
    {
        Rng init(0);
        std::unique_ptr<det::Detector3D> m = det::build_detector(s2, init);
        nn::save_checkpoint(teacher, m->module(), nullptr, nn::TrainState{});
    }
    std::printf("lsf bench detector --lsf: %s (%s), %s, frame index %lld, batch 1, candidates %s, FCA %g (%s), "
                "GERA %g, %d reps after a warm-up\n", cfg_in.source_file.c_str(), cfg_in.model.name.c_str(),
                what.c_str(), (long long)frame, candidates.c_str(), s2.lsf->fca.weight, s2.lsf->fca.mode.c_str(),
                s2.lsf->gera.weight, reps);
    const Parts pp = time_steps(plain, Mode::plain, root, frame, reps, "");
    const Parts p1 = time_steps(s1, Mode::stage1, root, frame, reps, "");
    const Parts p2 = time_steps(s2, Mode::stage2, root, frame, reps, teacher);
    std::filesystem::remove(teacher);
    std::printf("\nstep (ms, min median)    total           data            selection       teacher         "
                "student fwd     backward+update   x plain (median)\n");
    const double base = bench::median_of(pp.total);
    for (const auto& [name, p] : {std::pair<const char*, const Parts*>{"plain", &pp}, {"LSF stage 1", &p1},
                                  {"LSF stage 2", &p2}})
        std::printf("%-22s %s %s %s %s %s %s     %.2f\n", name, cell(p->total).c_str(), cell(p->data).c_str(),
                    cell(p->selection).c_str(), cell(p->teacher).c_str(), cell(p->forward).c_str(),
                    cell(p->backward).c_str(), bench::median_of(p->total) / base);
    return 0;
}

}  // namespace lsf::app
