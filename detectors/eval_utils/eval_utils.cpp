// evaluate_detector: see eval_utils.h.
#include "detectors/eval_utils/eval_utils.h"

#include <chrono>
#include <filesystem>

#include "detectors/datasets/kitti/kitti_results.h"
#include "lib/io/kitti.h"

namespace lsf::det {

EvalRun evaluate_detector(Detector3D& det, const DetectorConfig& cfg, const DetectionDataset& data,
                          const EvalRunOptions& o, const std::function<void(int64_t, int64_t)>& progress) {
    LSF_CHECK(!data.training(), "evaluate_detector: the dataset must be opened for testing");
    if (!o.result_dir.empty()) std::filesystem::create_directories(o.result_dir);
    det.module().eval();
    EvalRun run;
    const int64_t n = o.max_frames >= 0 ? std::min(o.max_frames, data.size()) : data.size();
    double predict_s = 0;
    for (int64_t i = 0; i < n; ++i) {
        const std::string& id = data.frame_id(i);
        Batch b;
        b.frames.push_back(data.get_item(i, 0, 0));  // test items are not augmented; seed unused
        const auto t0 = std::chrono::steady_clock::now();
        std::vector<Detections> d = det.predict(b);
        predict_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const KittiDataset& k = data.kitti();
        const Calib calib = read_kitti_calib(k.calib_path(id));
        int w = 0, h = 0;
        if (std::filesystem::exists(k.image_path(id))) {
            const auto wh = read_png_size(k.image_path(id));
            w = wh[0];
            h = wh[1];
        }
        std::vector<KittiObject> objs = to_kitti_objects(d[0], cfg.class_names, calib, w, h);
        if (!o.result_dir.empty()) write_kitti_result(o.result_dir + "/" + id + ".txt", objs);
        run.ids.push_back(id);
        run.det.push_back(std::move(objs));
        run.gt.push_back(read_kitti_label(k.label_path(id)));
        run.raw.push_back(std::move(d[0]));
        if (progress) progress(i + 1, n);
    }
    eval::EvalOptions eo;
    eo.classes = cfg.class_names;
    run.result = eval::evaluate_kitti(run.gt, run.det, eo);
    run.table = eval::format_openpcdet_table(run.result);
    run.seconds_per_frame = n > 0 ? predict_s / double(n) : 0;
    return run;
}

double ap3d_r40_moderate(const eval::EvalResult& r, const std::string& cls) {
    for (const eval::ClassResult& c : r.classes)
        if (c.name == cls && c.eval_3d) return eval::ap_r40(c.precision[0][eval::k3d][1]);
    return -1;
}

}  // namespace lsf::det
