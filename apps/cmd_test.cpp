// `lsf test`: OpenPCDet's tools/test.py on the CPU (docs/training.md). Rebuilds the
// detector from a checkpoint (its own config, or --cfg / --set), predicts every frame of a split
// (apps/trainer.h run_inference): one KITTI result file per frame in OUT/final_result/data/, the
// KITTI evaluation (OUT/result.txt = OpenPCDet's AP table, printed; OUT/eval.json = AP_R40 with the
// cross-domain protocol and the reported values, docs/eval.md),
// per-stage timings, and with --render N BEV pictures of the first N frames in OUT/bev/.
#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "apps/cli.h"
#include "apps/target_cfg.h"
#include "apps/trainer.h"
#include "lib/core/check.h"
#include "lib/eval/eval_report.h"
#include "lib/io/io_util.h"
#include "lib/io/run_folder.h"

using namespace lsf;
namespace fs = std::filesystem;

namespace {

const char* kTestUsage =
    "usage: lsf test --ckpt CKPT --data ROOT [--split val] [--out DIR] [--render N] [--render-score 0.3]\n"
    "                [--cfg CFG] [--target-cfg DATASET.yaml] [--set K=V ...] [--no-eval] [--threads N]\n"
    "                [--no-progress] [--precision f32|bf16|int8 [--calib-frames 8] [--calib-split S] [--calib-data ROOT]\n"
    "                [--save-calib FILE | --calib-file FILE]]\n"
    "  Writes DIR/final_result/data/NNNNNN.txt (KITTI results), DIR/result.txt (AP table),\n"
    "  DIR/eval.json (AP_R40, protocol, reported values; docs/eval.md) and DIR/bev/NNNNNN.png (the\n"
    "  first N frames: ground truth green, detections red). The config comes from the checkpoint\n"
    "  unless --cfg is given; --set applies to it, e.g. another domain's DATA_CONFIG.SHIFT_COOR=[0,0,1.6],\n"
    "  DATA_CONFIG.FOV_POINTS_ONLY, DATA_CONFIG.EVAL_MODE=kitti|overall,\n"
    "  DATA_CONFIG.TEST.BOX_FILTER.FOV_FILTER, MODEL.DENSE_HEAD.ANCHOR_GENERATOR_CONFIG.0.anchor_sizes.\n"
    "  --target-cfg: a file of DATA_CONFIG keys (data/cfgs/dataset_targets/) applied as --set before the\n"
    "  --set options; POINT_CLOUD_RANGE, DATA_PROCESSOR, DATA_AUGMENTOR, POINT_FEATURE_ENCODING stay\n"
    "  the model's. --split: an ImageSets name whose file exists, or 'all' for every frame (default: the config's\n"
    "  DATA_SPLIT.test). DIR default: next to the checkpoint, <ckpt dir>/../eval/<ckpt name>/<split>;\n"
    "  DIR may not be an input folder. OpenPCDet spelling --cfg_file accepted.\n"
    "  --precision bf16: the BEV backbone and dense head in bf16 with f32 accumulation (needs a CPU\n"
    "  with AVX512_BF16; docs/performance.md).\n"
    "  --precision int8: the BEV backbone quantised (u8 activations, s8 weights, s32 accumulation;\n"
    "  needs a CPU with AVX512_VNNI), calibrated first on --calib-frames frames of the evaluated split\n"
    "  (or of --calib-split of --calib-data ROOT), evenly spaced (docs/performance.md, \"int8 inference\");\n"
    "  --save-calib FILE writes that calibration, --calib-file FILE uses one instead of calibrating.\n";

void print_timings(const app::StageTimes& t) {
    const double n = double(std::max<int64_t>(t.frames, 1));
    std::printf("timing over %lld frames (ms per frame): read+voxelise %.1f  forward %.1f  write %.1f\n",
                (long long)t.frames, 1e3 * t.load / n, 1e3 * t.forward / n, 1e3 * t.write / n);
    std::printf("  forward by stage:");
    for (const auto& [name, s] : t.stages) std::printf("  %s %.1f", name.c_str(), 1e3 * s / n);
    std::printf("\n");
}

// The "protocol" entry of eval.json (docs/eval.md): what a cross-domain table must state.
eval::EvalProtocol protocol_of(const det::DetectorConfig& cfg, const std::string& ckpt, const std::string& root,
                               const std::string& split) {
    const det::DataConfig& d = cfg.data_config;
    auto str = [](const std::string& s) {
        std::string q = "\"";
        for (char c : s) q += (c == '"' || c == '\\') ? std::string("\\") + c : std::string(1, c);
        return q + "\"";
    };
    auto list = [](const std::vector<double>& v) {
        std::string q = "[";
        for (size_t i = 0; i < v.size(); ++i) q += strprintf("%s%g", i ? ", " : "", v[i]);
        return q + "]";
    };
    std::string anchors = "[";
    for (size_t i = 0; i < cfg.model.dense_head.anchor_generator_config.size(); ++i) {
        const det::AnchorGeneratorConfig& g = cfg.model.dense_head.anchor_generator_config[i];
        anchors += strprintf("%s{\"class_name\": %s, \"anchor_sizes\": [", i ? ", " : "", str(g.class_name).c_str());
        for (size_t k = 0; k < g.anchor_sizes.size(); ++k) anchors += (k ? ", " : "") + list(g.anchor_sizes[k]);
        anchors += "], \"anchor_bottom_heights\": " + list(g.anchor_bottom_heights) + "}";
    }
    anchors += "]";
    eval::EvalProtocol p;
    p.eval_mode = d.eval_mode;
    p.settings = {{"checkpoint", str(ckpt)},
                  {"data", str(root)},
                  {"split", str(split)},
                  {"shift_coor", list(d.shift_coor)},
                  {"fov_points_only", d.fov_points_only ? "true" : "false"},
                  {"fov_filter", d.test.box_filter.fov_filter ? "true" : "false"},
                  {"eval_in_range", d.test.eval_in_range ? "true" : "false"},
                  {"point_cloud_range", list(d.point_cloud_range)},
                  {"anchors", anchors}};
    return p;
}

int run_test(int argc, char** argv) {
    app::Args a(argc, argv,
                {"--ckpt", "--data", "--split", "--out", "--render", "--render-score", "--cfg", "--cfg_file",
                 "--set", "--threads", "--target-cfg", "--precision", "--calib-frames", "--calib-split",
                 "--calib-data", "--calib-file", "--save-calib"},
                {"--no-eval", "--no-progress", "--help"});
    if (a.has("--help")) {
        std::fputs(kTestUsage, stdout);
        return 0;
    }
    LSF_CHECK(a.positional().empty(), "test: unexpected argument '%s'", a.positional()[0].c_str());
    app::set_threads(a);
    const nn::Precision precision = app::precision_option(a);
    const std::string ckpt = a.str("--ckpt");
    const std::string cfg_path = a.str(a.one_of({"--cfg", "--cfg_file"}), "");
    const int64_t render = a.integer("--render", 0, 0, 1000000000);  // every option before the checkpoint
    const double render_score = a.number("--render-score", 0.3, 0, 1);
    const std::string data = a.str("--data", ""), split_opt = a.str("--split", ""), out_opt = a.str("--out", "");
    std::vector<std::string> overrides, kept;  // --target-cfg first, so --set wins
    if (a.has("--target-cfg")) overrides = app::target_cfg_overrides(a.str("--target-cfg"), &kept);
    for (const std::string& s : a.all("--set")) overrides.push_back(s);
    det::LoadedDetector m = det::load_detector(ckpt, cfg_path, overrides);
    if (!kept.empty()) {
        std::string k;
        for (const std::string& s : kept) k += (k.empty() ? "" : ", ") + s;
        std::printf("--target-cfg: %s kept from the model\n", k.c_str());
    }
    const std::string root = data.empty() ? m.cfg.data_config.data_path : data;
    const std::string split = split_opt.empty() ? m.cfg.data_config.data_split.test : split_opt;
    if (precision == nn::Precision::int8)
        app::int8_from_options(a, *m.det, m.cfg, root, split);
    else m.det->set_inference_precision(precision);
    const std::string out = !out_opt.empty() ? out_opt :
        (fs::path(ckpt).parent_path() / ".." / "eval" / fs::path(ckpt).stem() / split).lexically_normal().string();
    // The result folders must not be input folders (by file identity: a symlink counts).
    for (const char* sub : {"/final_result/data", "/bev", ""})
        for (const char* in : {"training/label_2", "training/velodyne", "training/calib", "training/image_2", "ImageSets",
                               ""})
            check_not_same(out + sub, root + "/" + in, "test: --out");
    check_not_same(out + "/result.txt", ckpt, "test: --out");
    check_not_same(out + "/eval.json", ckpt, "test: --out");
    fs::create_directories(out);
    if (render > 0) fs::create_directories(out + "/bev");
    std::printf("lsf test: %s (%s, %s) on %s split '%s' -> %s\n", ckpt.c_str(), m.cfg.model.name.c_str(),
                nn::precision_name(precision), root.c_str(), split.c_str(), out.c_str());
    std::fflush(stdout);

    auto on_frame = [&](int64_t i, const std::string& id, const det::FrameData& f, const det::Detections& d) {
        if (i < render) app::render_frame_png(out + "/bev/" + id + ".png", m.cfg, f, d, render_score);
    };
    const app::InferenceOutput inf = app::run_inference(*m.det, m.cfg, root, split, out + "/final_result/data",
                                                        !a.has("--no-progress"), on_frame);
    size_t boxes = 0;
    for (const det::Detections& d : inf.detections) boxes += d.boxes.size();
    std::printf("%zu frames, %zu detections; result files: %s/final_result/data/\n", inf.ids.size(), boxes,
                out.c_str());
    if (!a.has("--no-eval")) {
        const det::DataConfig& dc = m.cfg.data_config;
        const eval::EvalResult r = app::evaluate_frames(inf, m.cfg.class_names, dc);
        const std::string table = eval::format_openpcdet_table(r);
        std::printf("%s", table.c_str());
        for (const eval::ClassResult& c : r.classes)
            if (!c.evaluated) std::printf("%s: no detections, not evaluated (KITTI devkit rule)\n", c.name.c_str());
        std::printf("%s", eval::reported_summary(r, true, dc.eval_mode).c_str());
        write_file_atomic(out + "/result.txt", table);
        const eval::EvalProtocol protocol = protocol_of(m.cfg, ckpt, root, split);
        write_file_atomic(out + "/eval.json", eval::eval_json(r, true, {}, &protocol));
        std::printf("AP table: %s/result.txt (JSON, AP_R40: %s/eval.json)\n", out.c_str(), out.c_str());
    }
    print_timings(inf.times);
    if (render > 0)
        std::printf("BEV pictures of %lld frames: %s/bev/\n", (long long)std::min<int64_t>(render, int64_t(inf.ids.size())),
                    out.c_str());
    return 0;
}

}  // namespace

LSF_COMMAND("test", "evaluate a trained detector on a KITTI-format split (tools/test.py)", run_test);
