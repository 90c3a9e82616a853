// `lsf test`: OpenPCDet's tools/test.py on the CPU (docs/training.md). Rebuilds the
// detector from a checkpoint (its own config, or --cfg / --set), predicts every frame of a split
// (apps/trainer.h run_inference): one KITTI result file per frame in OUT/final_result/data/, the
// KITTI evaluation (OUT/result.txt = OpenPCDet's AP table, printed; OUT/eval.json = AP_R40),
// per-stage timings, and with --render N BEV pictures of the first N frames in OUT/bev/.
#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "apps/cli.h"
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
    "                [--cfg CFG] [--set K=V ...] [--no-eval] [--threads N] [--no-progress]\n"
    "                [--precision f32|bf16]\n"
    "  Writes DIR/final_result/data/NNNNNN.txt (KITTI results), DIR/result.txt (AP table),\n"
    "  DIR/eval.json (AP_R40) and DIR/bev/NNNNNN.png (the first N frames: ground truth green,\n"
    "  detections red). The config comes from the checkpoint unless --cfg is given. --split: an\n"
    "  ImageSets name whose file exists, or 'all' for every frame (default: the config's\n"
    "  DATA_SPLIT.test). DIR default: next to the checkpoint, <ckpt dir>/../eval/<ckpt name>/<split>;\n"
    "  DIR may not be an input folder. OpenPCDet spelling --cfg_file accepted.\n"
    "  --precision bf16: the BEV backbone and dense head in bf16 with f32 accumulation (needs a CPU\n"
    "  with AVX512_BF16; docs/performance.md).\n";

void print_timings(const app::StageTimes& t) {
    const double n = double(std::max<int64_t>(t.frames, 1));
    std::printf("timing over %lld frames (ms per frame): read+voxelise %.1f  forward %.1f  write %.1f\n",
                (long long)t.frames, 1e3 * t.load / n, 1e3 * t.forward / n, 1e3 * t.write / n);
    std::printf("  forward by stage:");
    for (const auto& [name, s] : t.stages) std::printf("  %s %.1f", name.c_str(), 1e3 * s / n);
    std::printf("\n");
}

int run_test(int argc, char** argv) {
    app::Args a(argc, argv,
                {"--ckpt", "--data", "--split", "--out", "--render", "--render-score", "--cfg", "--cfg_file",
                 "--set", "--threads", "--precision"},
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
    det::LoadedDetector m = det::load_detector(ckpt, cfg_path, a.all("--set"));
    m.det->set_inference_precision(precision);
    const std::string root = data.empty() ? m.cfg.data_config.data_path : data;
    const std::string split = split_opt.empty() ? m.cfg.data_config.data_split.test : split_opt;
    const std::string out = !out_opt.empty() ? out_opt :
        (fs::path(ckpt).parent_path() / ".." / "eval" / fs::path(ckpt).stem() / split).lexically_normal().string();
    // The result folders must not be input folders (by file identity: a symlink counts).
    for (const std::string& sub : {"/final_result/data", "/bev", ""})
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
        const eval::EvalResult r = app::evaluate_frames(root, inf, m.cfg.class_names);
        const std::string table = eval::format_openpcdet_table(r);
        std::printf("%s", table.c_str());
        for (const eval::ClassResult& c : r.classes)
            if (!c.evaluated) std::printf("%s: no detections, not evaluated (KITTI devkit rule)\n", c.name.c_str());
        write_file_atomic(out + "/result.txt", table);
        write_file_atomic(out + "/eval.json", eval::eval_json(r, true, {}));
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
