// apps/trainer.cpp. See trainer.h: checkpoint ->
// model, detections -> KITTI result files, inference over a split with stage timings, evaluation,
// and the user-facing training run (progress, log, per-epoch validation) around det::train_model.
#include "apps/trainer.h"

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "apps/cli.h"
#include "apps/render_bev.h"
#include "detectors/config/config.h"
#include "detectors/datasets/kitti/cross_domain.h"
#include "detectors/datasets/kitti/kitti_results.h"
#include "detectors/datasets/dataset.h"
#include "lib/core/check.h"
#include "lib/core/clock.h"
#include "lib/eval/eval_report.h"
#include "lib/geometry/transforms.h"
#include "lib/io/io_util.h"
#include "lib/io/kitti.h"
#include "lib/io/kitti_dataset.h"
#include "nn/checkpoint.h"

namespace lsf::app {
namespace fs = std::filesystem;

// ---------------- RunLog ----------------
RunLog::RunLog(const std::string& path, bool echo) : echo_(echo) {
    f_ = std::fopen(path.c_str(), "a");
    LSF_CHECK(f_ != nullptr, "cannot open log file %s", path.c_str());
}
RunLog::~RunLog() {
    if (f_) std::fclose(f_);
}
void RunLog::quiet_line(const std::string& s) {
    std::fprintf(f_, "%s\n", s.c_str());
    std::fflush(f_);
}
void RunLog::line(const std::string& s) {
    quiet_line(s);
    if (echo_) {
        if (isatty(fileno(stderr))) std::fprintf(stderr, "\r\033[K");  // clear a progress bar being drawn
        std::printf("%s\n", s.c_str());
        std::fflush(stdout);
    }
}

// ---------------- result files ----------------
nn::Precision precision_option(const Args& a) {
    const nn::Precision p = nn::parse_precision(a.str("--precision", "f32"));
    nn::require_precision(p, std::string("--precision ") + nn::precision_name(p));
    return p;
}

int calib_frames_option(const Args& a) { return int(a.integer("--calib-frames", 8, 1, 100000)); }

void calibrate_int8(det::Detector3D& model, const std::vector<const det::Batch*>& batches, const std::string& what,
                    FILE* log) {
    const double t0 = now_s();
    model.module().eval();
    model.calibrate_int8(batches);
    model.set_inference_precision(nn::Precision::int8);
    const nn::Int8Calibration* c = model.int8_calibration();
    LSF_CHECK(c, "int8 calibration: the model kept no calibration");
    std::string ranges;
    for (float m : c->act_max) ranges += strprintf("%s%.3g", ranges.empty() ? "" : " ", double(m));
    std::fprintf(log, "int8 calibration: %d frames (%s), %.1f s; max |activation| per quantised tensor (input, then each "
                "block conv): %s\n", c->frames, what.c_str(), now_s() - t0, ranges.c_str());
    std::fflush(log);
}

void write_int8_calibration(const std::string& path, const nn::Int8Calibration& c) {
    std::string t = strprintf("lsf-int8-calibration 1\nframes %d\ninput_min %.9g\nact_max", c.frames,
                              double(c.input_min));
    for (float m : c.act_max) t += strprintf(" %.9g", double(m));
    write_file_atomic(path, t + "\n");
}

nn::Int8Calibration read_int8_calibration(const std::string& path) {
    const std::vector<std::string> lines = split_lines(read_file_text(path));
    nn::Int8Calibration c;
    bool frames = false, input_min = false;
    auto number = [&](const std::string& v, size_t line) {
        char* end = nullptr;
        const double x = std::strtod(v.c_str(), &end);
        LSF_CHECK(end && *end == 0 && std::isfinite(x), "%s:%zu: '%s' is not a number", path.c_str(), line, v.c_str());
        return x;
    };
    for (size_t i = 0; i < lines.size(); ++i) {
        const std::vector<std::string> w = split_blanks(lines[i]);
        if (i == 0) {
            LSF_CHECK(w.size() == 2 && w[0] == "lsf-int8-calibration" && w[1] == "1",
                      "%s:1: not an int8 calibration file (expected 'lsf-int8-calibration 1')", path.c_str());
            continue;
        }
        if (w.empty()) continue;
        if (w[0] == "frames" && w.size() == 2) c.frames = int(number(w[1], i + 1)), frames = true;
        else if (w[0] == "input_min" && w.size() == 2) c.input_min = float(number(w[1], i + 1)), input_min = true;
        else if (w[0] == "act_max" && w.size() >= 2)
            for (size_t k = 1; k < w.size(); ++k) c.act_max.push_back(float(number(w[k], i + 1)));
        else LSF_FAIL("%s:%zu: unexpected line '%s' (frames, input_min, act_max)", path.c_str(), i + 1, lines[i].c_str());
    }
    LSF_CHECK(!lines.empty(), "%s: empty file, not an int8 calibration", path.c_str());
    LSF_CHECK(frames && input_min && !c.act_max.empty() && c.frames > 0,
              "%s: an int8 calibration needs 'frames' (> 0), 'input_min' and 'act_max' lines", path.c_str());
    return c;
}

void use_int8_calibration(det::Detector3D& model, const std::string& path, FILE* log) {
    const nn::Int8Calibration c = read_int8_calibration(path);
    try {
        model.set_int8_calibration(c);
        model.set_inference_precision(nn::Precision::int8);
    } catch (const Error& e) {
        LSF_FAIL("%s: %s", path.c_str(), e.what());
    }
    std::fprintf(log, "int8 calibration: read from %s (%d frames, %zu ranges)\n", path.c_str(), c.frames,
                 c.act_max.size());
    std::fflush(log);
}

void int8_from_options(const Args& a, det::Detector3D& model, const det::DetectorConfig& cfg, const std::string& root,
                       const std::string& split, FILE* log) {
    if (a.has("--calib-file")) return use_int8_calibration(model, a.str("--calib-file"), log);
    calibrate_int8(model, cfg, a.str("--calib-data", root), a.str("--calib-split", split), calib_frames_option(a), log);
    if (a.has("--save-calib")) {
        write_int8_calibration(a.str("--save-calib"), *model.int8_calibration());
        std::fprintf(log, "int8 calibration written to %s\n", a.str("--save-calib").c_str());
    }
}

void calibrate_int8(det::Detector3D& model, const det::DetectorConfig& cfg, const std::string& root,
                    const std::string& split, int frames, FILE* log) {
    det::DetectionDataset data(cfg, root, false, split);
    LSF_CHECK(data.size() > 0, "int8 calibration: split '%s' of %s has no frames", split.c_str(), root.c_str());
    const int64_t n = std::min<int64_t>(frames, data.size());
    std::vector<det::Batch> batches(static_cast<size_t>(n));
    std::vector<const det::Batch*> ptrs;
    std::string ids;
    for (int64_t i = 0; i < n; ++i) {
        const int64_t k = i * data.size() / n;
        batches[size_t(i)].frames.push_back(data.get_item(k, 0, 0));
        ptrs.push_back(&batches[size_t(i)]);
        if (i < 4) ids += (ids.empty() ? "" : ", ") + data.frame_id(k);
    }
    if (n > 4) ids += ", ...";
    calibrate_int8(model, ptrs, strprintf("split '%s' of %s, evenly spaced: %s", split.c_str(), root.c_str(),
                                          ids.c_str()), log);
}

Calib nominal_calib() {
    Calib c;
    c.P2 = {721.5377, 0, 609.5593, 0, 0, 721.5377, 172.854, 0, 0, 0, 1, 0};
    c.R0_rect = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    c.Tr_velo_to_cam = {0, -1, 0, 0, 0, 0, -1, 0, 1, 0, 0, 0};
    return c;
}

// ---------------- inference + evaluation ----------------
InferenceOutput run_inference(det::Detector3D& model, const det::DetectorConfig& cfg, const std::string& root,
                              const std::string& split, const std::string& result_dir, bool progress,
                              const FrameCallback& on_frame) {
    det::DetectionDataset data(cfg, root, false, split);
    const KittiDataset& kitti = data.kitti();
    if (!result_dir.empty()) fs::create_directories(result_dir);
    model.module().eval();
    InferenceOutput out;
    det::StageTimer timer;  // per-stage times of predict, summed over the frames
    Progress bar("test", data.size());
    for (int64_t i = 0; i < data.size(); ++i) {
        const std::string& id = data.frame_id(i);
        double t0 = now_s();
        det::Batch batch;
        batch.frames.push_back(data.get_item(i, 0, 0));
        out.times.load += now_s() - t0;
        t0 = now_s();
        std::vector<det::Detections> d = model.predict(batch, &timer);
        out.times.forward += now_s() - t0;
        LSF_CHECK(d.size() == 1, "predict returned %zu frames for 1", d.size());
        t0 = now_s();
        const std::string calib_path = kitti.calib_path(id), image_path = kitti.image_path(id);
        const Calib calib = read_kitti_calib(calib_path);  // a KITTI root has one per frame
        std::array<int, 2> wh{0, 0};
        if (file_exists(image_path)) wh = read_png_size(image_path);
        LSF_CHECK(!cfg.data_config.test.box_filter.fov_filter || wh[0] > 0,
                  "DATA_CONFIG.TEST.BOX_FILTER.FOV_FILTER needs the image size: %s missing", image_path.c_str());
        det::Detections net;  // the network's frame, for on_frame (drawn over the shifted input points)
        if (on_frame) net = d[0];
        det::to_dataset_frame(cfg.data_config, calib, wh[0], wh[1], &d[0]);  // SHIFT_COOR back, FOV filter
        std::vector<KittiObject> objs = det::to_kitti_objects(d[0], cfg.class_names, calib, wh[0], wh[1]);
        if (!result_dir.empty()) write_kitti_result(result_dir + "/" + id + ".txt", objs);
        out.times.write += now_s() - t0;
        out.times.frames++;
        if (on_frame) on_frame(i, id, batch.frames[0], net);
        out.ids.push_back(id);
        out.detections.push_back(std::move(d[0]));
        out.objects.push_back(std::move(objs));
        out.calibs.push_back(calib);
        out.label_paths.push_back(kitti.label_path(id));
        if (progress) bar.update(i + 1, strprintf("%zu boxes", out.detections.back().boxes.size()));
    }
    if (progress) bar.finish();
    out.times.stages = timer.stages();
    return out;
}

eval::EvalResult evaluate_frames(const InferenceOutput& inf, const std::vector<std::string>& classes,
                                 const det::DataConfig& dc) {
    const std::string& eval_mode = dc.eval_mode;
    LSF_CHECK(eval_mode == "kitti" || eval_mode == "overall", "evaluation: EVAL_MODE '%s' (kitti, overall)",
              eval_mode.c_str());
    std::vector<std::vector<KittiObject>> gt, det = inf.objects;
    for (size_t i = 0; i < inf.ids.size(); ++i) {
        const std::string& p = inf.label_paths[i];
        LSF_CHECK(file_exists(p), "evaluation: label file %s missing", p.c_str());
        gt.push_back(eval::parse_eval_objects(read_file_text(p), false, p));
        if (dc.test.eval_in_range) {
            gt[i] = det::objects_in_range(std::move(gt[i]), inf.calibs[i], dc);
            det[i] = det::objects_in_range(std::move(det[i]), inf.calibs[i], dc);
        }
    }
    if (eval_mode == "overall")  // ST3D's 360-degree protocol (docs/eval.md)
        for (size_t i = 0; i < gt.size(); ++i) {
            gt[i] = eval::to_overall_objects(gt[i], classes);
            det[i] = eval::to_overall_objects(det[i], classes);
        }
    eval::EvalOptions opt;
    opt.classes = classes;
    return eval::evaluate_kitti(gt, det, opt);
}

double ap_of(const eval::EvalResult& r, const std::string& cls, int metric, int difficulty, bool r40) {
    for (const eval::ClassResult& c : r.classes)
        if (c.name == cls && c.evaluated) {
            const eval::Curve& curve = c.precision[0][size_t(metric)][size_t(difficulty)];
            return r40 ? eval::ap_r40(curve) : eval::ap_r11(curve);
        }
    return 0;
}

void render_frame_png(const std::string& path, const det::DetectorConfig& cfg, const det::FrameData& frame,
                      const det::Detections& d, double min_score) {
    const std::vector<double>& r = cfg.data_config.point_cloud_range;
    BevOptions o;
    o.x_min = r.at(0), o.y_min = r.at(1), o.z_min = r.at(2), o.x_max = r.at(3), o.y_max = r.at(4), o.z_max = r.at(5);
    o.min_score = min_score;
    PointCloud pc;
    pc.dim = frame.num_point_features;
    pc.data = frame.points;
    std::vector<Box3D> gt;
    for (int64_t g = 0; g < frame.gt.count(); ++g) {
        const float* b = frame.gt.boxes.data() + g * 7;
        gt.push_back(Box3D{b[0], b[1], b[2], b[3], b[4], b[5], b[6]});
    }
    const std::vector<double> scores(d.scores.begin(), d.scores.end());
    write_image_atomic(path, render_bev(pc, gt, d.boxes, scores, o));
}

// ---------------- training run ----------------
namespace {

std::string terms_text(const det::IterReport& r) {
    std::string s;
    for (const auto& [name, v] : r.terms) {
        std::string n = name;
        if (n.rfind("rpn_loss_", 0) == 0) n = n.substr(9);
        else if (n.rfind("rcnn_loss_", 0) == 0) n = "rcnn_" + n.substr(10);
        s += strprintf(" %s %.3f", n.c_str(), v);
    }
    return s;
}

// Validation after an epoch: the checkpoint just written, reloaded, on the test split.
void validate_epoch(const det::DetectorConfig& cfg, const TrainAppOptions& o, int epoch, const std::string& ckpt,
                    RunLog& log) {
    det::LoadedDetector m = det::load_detector(ckpt);
    const std::string split = o.eval_split.empty() ? cfg.data_config.data_split.test : o.eval_split;
    const std::string dir = o.train.out_dir + "/eval/epoch_" + std::to_string(epoch) + "/" + split;
    const double t0 = now_s();
    InferenceOutput inf = run_inference(*m.det, m.cfg, o.train.data_root, split, dir + "/final_result/data", false);
    const eval::EvalResult r = evaluate_frames(inf, m.cfg.class_names, m.cfg.data_config);
    write_file_atomic(dir + "/result.txt", eval::format_openpcdet_table(r));
    const std::string csv_path = o.train.out_dir + "/eval_metrics.csv";
    const bool fresh = !file_exists(csv_path);
    std::ofstream csv(csv_path, std::ios::app);
    if (fresh) {
        csv << "epoch,split,frames,class";
        for (const char* m3 : {"3d", "bev", "bbox"})
            for (const char* d : {"easy", "moderate", "hard"}) csv << "," << m3 << "_r40_" << d;
        csv << "\n";
    }
    for (const std::string& cls : m.cfg.class_names) {
        csv << epoch << "," << split << "," << inf.ids.size() << "," << cls;
        for (int metric : {eval::k3d, eval::kBev, eval::kBbox})
            for (int d = 0; d < 3; ++d) csv << "," << ap_of(r, cls, metric, d);
        csv << "\n";
        log.line(strprintf("epoch %d validation (%s, %zu frames, %.1f s): %s 3D AP_R40 %.2f / %.2f / %.2f  "
                           "BEV %.2f / %.2f / %.2f (easy / moderate / hard)",
                           epoch, split.c_str(), inf.ids.size(), now_s() - t0, cls.c_str(),
                           ap_of(r, cls, eval::k3d, 0), ap_of(r, cls, eval::k3d, 1), ap_of(r, cls, eval::k3d, 2),
                           ap_of(r, cls, eval::kBev, 0), ap_of(r, cls, eval::kBev, 1), ap_of(r, cls, eval::kBev, 2)));
    }
}

// eval_metrics.csv when a resumed run starts after `done` epochs: the header and the rows of epochs
// <= done (a killed run validated epochs it trains again), rewritten atomically.
void trim_eval_metrics(const std::string& path, int done) {
    if (!file_exists(path)) return;
    std::string kept;
    for (const std::string& line : split_lines(read_file_text(path))) {
        long long e = -1;
        if (line.rfind("epoch,", 0) == 0 || (parse_int(line.substr(0, line.find(',')), &e) && e <= done))
            kept += line + "\n";
    }
    write_file_atomic(path, kept);
}

}  // namespace

det::TrainResult run_training(const det::DetectorConfig& cfg, const TrainAppOptions& o, RunLog& log) {
    log.quiet_line("---- resolved config ----\n" + det::config_to_yaml(cfg) + "---- end of config ----");
    std::unique_ptr<Progress> bar;
    int64_t first_iter = -1;
    const double t_start = now_s();
    auto on_iter = [&](const det::IterReport& r) {
        if (!bar) {
            first_iter = r.total_iter;
            if (r.total_iter > 0) trim_eval_metrics(o.train.out_dir + "/eval_metrics.csv", r.epoch);
            bar = std::make_unique<Progress>("train", int64_t(r.num_epochs) * r.iters_per_epoch - r.total_iter);
            log.line(strprintf("training: %d epochs x %lld iterations, starting at epoch %d iteration %lld",
                               r.num_epochs, (long long)r.iters_per_epoch, r.epoch + 1, (long long)r.total_iter));
        }
        const std::string extra = strprintf("ep %d/%d lr %.2e%s", r.epoch + 1, r.num_epochs, r.lr,
                                            terms_text(r).c_str());
        if (o.progress) bar->update(r.total_iter + 1 - first_iter, extra);
        if (r.total_iter % 50 == 0 || r.iter_in_epoch + 1 == r.iters_per_epoch)
            log.quiet_line(strprintf("epoch %d iter %lld/%lld (total %lld) %.3f s/it grad_norm %.3f %s", r.epoch + 1,
                                     (long long)(r.iter_in_epoch + 1), (long long)r.iters_per_epoch,
                                     (long long)r.total_iter, r.seconds, r.grad_norm, extra.c_str()));
    };
    auto on_epoch = [&](int epoch, const std::string& ckpt) {
        log.quiet_line(strprintf("epoch %d done after %.1f s: checkpoint %s", epoch, now_s() - t_start,
                                 ckpt.c_str()));
        const int E = o.train.epochs > 0 ? o.train.epochs : cfg.optimization.num_epochs;
        if (o.eval_every > 0 && (epoch % o.eval_every == 0 || epoch == E)) validate_epoch(cfg, o, epoch, ckpt, log);
    };
    det::TrainResult res;
    try {
        res = det::train_model(cfg, o.train, on_iter, on_epoch);
    } catch (const std::exception& e) {
        if (bar) std::fprintf(stderr, "\n");
        log.quiet_line(std::string("error: ") + e.what());
        throw;
    }
    if (res.start_epoch >= res.num_epochs) {
        log.line(strprintf("nothing to train: %s already holds all %d epochs (%s); pass --epochs N > %d to train "
                           "longer", o.train.out_dir.c_str(), res.num_epochs, res.last_checkpoint.c_str(),
                           res.num_epochs));
        return res;
    }
    if (bar && o.progress) bar->finish(strprintf("last loss %.4f", res.last_loss));
    log.line(strprintf("training finished: %d epochs, %lld iterations, %.1f s, last checkpoint %s", res.epochs_done,
                       (long long)res.iterations, now_s() - t_start, res.last_checkpoint.c_str()));
    return res;
}

}  // namespace lsf::app
