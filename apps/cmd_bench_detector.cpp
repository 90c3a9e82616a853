// apps/cmd_bench_detector.cpp. `lsf bench detector`: per-stage forward times (VFE, 3-D
// backbone, HeightCompression, BEV backbone, dense head, post-processing / ROI head) and forward +
// backward times of a config on a real KITTI frame (../shared/data/real/kitti_openpcdet_pr653 when
// present, else a simulated kitti-like frame); peak memory of inference measured in a child process
// that only builds the model, reads the frame and runs the forwards (VmHWM + allocator peak); the
// same-run dense ceiling (the network's dense 2-D MACs at the best oneDNN 3x3-conv rate of this run,
// sampled after every timed repetition) and the same BEV backbone + head in tuned PyTorch
// (benchmarks/dense_bev_torch.py, docs/performance.md). Method: docs/performance.md (min and median of --reps).
#include <omp.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "apps/bench/bench_util.h"
#include "apps/bench/detector_scaling.h"
#include "apps/bench/fma_peak.h"
#include "apps/bench/lsf_bench.h"
#include "apps/bench/train_precision.h"
#include "apps/cli.h"
#include "apps/sensor_profile_yaml.h"
#include "apps/trainer.h"
#include "detectors/backbones_3d/spconv_backbone.h"
#include "detectors/config/config.h"
#include "detectors/config/grid_info.h"
#include "detectors/datasets/dataset.h"
#include "detectors/detector.h"
#include "lib/autograd/autograd.h"
#include "lib/core/allocator.h"
#include "lib/core/check.h"
#include "lib/core/clock.h"
#include "lib/core/cpu_features.h"
#include "lib/io/kitti.h"
#include "lib/io/kitti_dataset.h"
#include "lib/sim/simulator.h"
#include "nn/fused/fused_sequential.h"
#include "nn/param_store.h"

namespace fs = std::filesystem;
using namespace lsf;
using bench::median_of;
using bench::min_of;

namespace {

const char* kUsage =
    "usage: lsf bench detector --cfg CFG.yaml [--data ROOT] [--frame ID] [--reps N] [--json FILE]\n"
    "                          [--threads N] [--no-backward] [--no-torch] [--python /usr/bin/python3]\n"
    "                          [--lsf [--candidates 64,32,16^]] [--precision f32|bf16|int8]\n"
    "                          [--sweep [--sweep-points N] [--sweep-profiles N]] [--threads-scaling]\n"
    "                          [--ab-rounds N] [--vs-cfg B.yaml] [--train-precision bf16]\n"
    "  --precision bf16: the eval forward in f32 and in bf16 interleaved (A B A B), per stage, with\n"
    "  the f32 / bf16 ratios and the dense 2-D stages against the FMA and bf16 dot-product peaks\n"    "  --precision int8: the same with int8 (and bf16 where the CPU has it) interleaved (A B C A B C),\n"
    "  int8 calibrated on the benchmark frame, against the int8 (vpdpbusd) dot-product peak\n"
    "  --train-precision bf16: the training step in f32 and in bf16 mixed precision interleaved\n"
    "  (A B A B), per part (step, forward, backward, BEV backbone forward, BEV chain backward), alone\n"
    "  --ab-rounds N: the PyTorch peer in N rounds alternating with ours (A B A B), ratio median + range\n"
    "  --vs-cfg B.yaml: the eval forwards of --cfg (A) and of B on the same frame, interleaved A B A B,\n"
    "  per stage and the ratio A / B (median + range); a PV-RCNN side also times its FPS alone after\n"
    "  each forward (its share of the forward; docs/performance.md)\n"
    "  --sweep: the forward against voxel count (simulated frames of every shipped profile + the real\n"
    "  KITTI scan when present), median and range, fitted exponent; --threads-scaling: forward and\n"
    "  training step at 1 and 2 threads, interleaved (docs/performance.md)\n"
    "  --lsf: the plain, LSF stage-1 and stage-2 training steps on the same frame, split into data,\n"
    "  selection, teacher, student forward and backward (docs/lsf.md)\n"
    "  input: ROOT (default ../shared/data/real/kitti_openpcdet_pr653, else one simulated kitti-like frame)\n"
    "  peak memory of inference is measured in a child process (this program with --inference-child)\n"
    "  that only builds the model, reads the frame and runs the forward passes\n";

struct Timer {  // min / median of a list of seconds
    std::vector<double> s;
    double min_ms() const { return 1e3 * min_of(s); }
    double med_ms() const { return 1e3 * median_of(s); }
};

// The BEV backbone + dense head as dense MACs (docs/detectors.md, docs/performance.md): 3x3 convs per block,
// transposed-conv (or strided-conv) up-sampling, 1x1 head convs. H, W = the BEV map.
double dense_2d_macs(const det::DetectorConfig& cfg, int64_t H, int64_t W, int64_t num_anchor_outputs) {
    const auto& b = cfg.model.backbone_2d;
    double macs = 0;
    int64_t cin = cfg.model.map_to_bev.num_bev_features, h = H, w = W, cup = 0;
    for (size_t i = 0; i < b.layer_nums.size(); ++i) {
        const int s = b.layer_strides[i], nf = b.num_filters[i];
        h = (h + s - 1) / s, w = (w + s - 1) / s;
        macs += double(h * w) * double(cin) * nf * 9 + double(b.layer_nums[i]) * double(h * w) * nf * nf * 9;
        const int up = b.upsample_strides[i], nu = b.num_upsample_filters[i];
        macs += double(h * w) * nf * nu * up * up;  // ConvTranspose2d k = s = up (up >= 1)
        cin = nf;
        cup += nu;
    }
    return macs + double(H * W) * double(cup) * double(num_anchor_outputs);
}

// The frame: a real KITTI root when present, else one simulated kitti-like frame in a temp root.
std::string input_root(const app::Args& a, std::string* what) {
    std::string root = a.str("--data", std::string(LSF_SOURCE_DIR) + "/../shared/data/real/kitti_openpcdet_pr653");
    if (fs::is_directory(root + "/training/velodyne")) {
        *what = "real KITTI frames in " + root;
        return root;
    }
    LSF_CHECK(!a.has("--data"), "bench detector: %s has no training/velodyne", root.c_str());
    root = "/tmp/lsf_bench_detector." + std::to_string(getpid());
    sim::SimProfile p = app::load_sim_profile(std::string(LSF_SOURCE_DIR) + "/data/sensors/kitti-like.yaml");
    for (const char* d : {"training/velodyne", "training/ring", "training/label_2", "training/calib",
                          "training/image_2", "ImageSets"})
        fs::create_directories(root + "/" + d);
    sim::write_sim_frame(root, "000000", sim::simulate_frame(p, 1, 0));
    *what = "a simulated kitti-like frame (real data absent)";
    return root;
}

struct StageRow {
    std::string name;
    Timer t;
};

// One repetition's stage times (and their total, the last row) appended to the rows, made on first use.
void append_stages(const det::StageTimer& t, std::vector<StageRow>* rows) {
    const auto& stages = t.stages();
    for (size_t k = 0; k < stages.size(); ++k) {
        if (rows->size() <= k) rows->push_back({stages[k].first, {}});
        (*rows)[k].t.s.push_back(stages[k].second);
    }
    if (rows->size() <= stages.size()) rows->push_back({"total", {}});
    rows->back().t.s.push_back(t.total());
}

// The ceiling's oneDNN 3x3-conv rate, sampled after every timed repetition (docs/performance.md: A B A B),
// so that the ceiling sees the same machine load as the times it is compared with.
struct RateSamples {
    std::vector<double> gflops;
    void sample() { gflops.push_back(bench::onednn_conv_gflops(1)); }
};

long minor_faults() {  // of this process so far (fresh pages touched: the cost docs/performance.md warns about)
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return u.ru_minflt;
}

// Eval-mode Detector3D::predict timed stage by stage (det::StageTimer), one warm-up + reps runs.
std::vector<StageRow> time_forward(det::Detector3D& model, const det::Batch& batch, int reps, size_t* boxes,
                                   RateSamples* rates, std::vector<double>* faults) {
    model.module().eval();
    std::vector<StageRow> rows;
    for (int r = 0; r < reps + 1; ++r) {
        det::StageTimer t;
        const long f0 = minor_faults();
        *boxes = model.predict(batch, &t)[0].boxes.size();
        if (r == 0) continue;  // warm-up
        faults->push_back(double(minor_faults() - f0));
        append_stages(t, &rows);
        rates->sample();
    }
    return rows;
}

// --precision bf16 | int8: eval-mode predict in f32 and in the other precisions on the same frame,
// interleaved A B A B (A B C A B C with int8 and bf16; two warm-ups of each), stage by stage; the
// f32 rows double as the forward rows of the report.
struct PrecisionRows {
    std::vector<nn::Precision> precs;            // precs[0] = f32
    std::vector<std::vector<StageRow>> rows;     // per precision
    std::vector<size_t> boxes;
};
PrecisionRows time_forward_precisions(det::Detector3D& model, const det::Batch& batch,
                                      const std::vector<nn::Precision>& precs, int reps, RateSamples* rates,
                                      std::vector<double>* faults) {
    model.module().eval();
    PrecisionRows out;
    out.precs = precs;
    out.rows.resize(precs.size());
    out.boxes.resize(precs.size());
    for (int r = 0; r < reps + 2; ++r)
        for (size_t k = 0; k < precs.size(); ++k) {
            model.set_inference_precision(precs[k]);
            const bool is_f32 = k == 0;
            det::StageTimer t;
            const long f0 = minor_faults();
            out.boxes[k] = model.predict(batch, &t)[0].boxes.size();
            if (r < 2) continue;  // warm-ups
            if (is_f32) faults->push_back(double(minor_faults() - f0));
            append_stages(t, &out.rows[k]);
            if (is_f32) rates->sample();
        }
    model.set_inference_precision(nn::Precision::f32);
    return out;
}

// The comparison table: per stage median [min - max] of each precision and of the per-repetition
// ratios f32 / other; the dense 2-D stages' rates against the same run's FMA peak and the
// precision's dot-product peak (bf16: vdpbf16ps GFLOP/s; int8: vpdpbusd GOP/s, 2 OP per MAC).
void print_precisions(const PrecisionRows& p, double bev_macs, double head_macs, double fma, double bf16_peak,
                      double vnni_peak) {
    auto range = [](const std::vector<double>& v, double scale) {
        return strprintf("%7.1f [%6.1f - %6.1f]", scale * median_of(v), scale * min_of(v),
                         scale * *std::max_element(v.begin(), v.end()));
    };
    std::string names, header = strprintf("  %-18s %-27s", "stage", "f32 ms");
    for (size_t k = 0; k < p.precs.size(); ++k) {
        names += std::string(k ? " vs " : "") + nn::precision_name(p.precs[k]);
        if (k) header += strprintf(" %-27s", (std::string(nn::precision_name(p.precs[k])) + " ms").c_str());
    }
    for (size_t k = 1; k < p.precs.size(); ++k)
        header += strprintf(" %-27s", (std::string("f32 / ") + nn::precision_name(p.precs[k]) + " per repetition").c_str());
    std::printf("\nforward %s, interleaved A B A B (%zu repetitions each; median [min - max])\n", names.c_str(),
                p.rows[0].empty() ? size_t(0) : p.rows[0][0].t.s.size());
    std::printf("%s\n", header.c_str());
    const std::vector<StageRow>& f = p.rows[0];
    for (size_t s = 0; s < f.size(); ++s) {
        std::string line = strprintf("  %-18s %-27s", f[s].name.c_str(), range(f[s].t.s, 1e3).c_str());
        for (size_t k = 1; k < p.precs.size(); ++k)
            line += strprintf(" %-27s", s < p.rows[k].size() ? range(p.rows[k][s].t.s, 1e3).c_str() : "-");
        for (size_t k = 1; k < p.precs.size() && s < p.rows[k].size(); ++k) {
            std::vector<double> ratio;
            for (size_t i = 0; i < f[s].t.s.size() && i < p.rows[k][s].t.s.size(); ++i)
                ratio.push_back(f[s].t.s[i] / std::max(p.rows[k][s].t.s[i], 1e-9));
            line += ratio.empty() ? " -" : strprintf(" %-27s", strprintf("%.2f [%.2f - %.2f]", median_of(ratio),
                                                     min_of(ratio), *std::max_element(ratio.begin(), ratio.end())).c_str());
        }
        std::printf("%s\n", line.c_str());
    }
    for (size_t s = 0; s < f.size(); ++s) {
        const double macs = f[s].name == "backbone_2d" ? bev_macs : f[s].name == "dense_head" ? head_macs : 0;
        if (macs <= 0) continue;
        const double g32 = 2 * macs / median_of(f[s].t.s) * 1e-9;
        std::string line = strprintf("  %s (%.2f GMAC): f32 %.0f GFLOP/s = %.0f %% of the FMA peak", f[s].name.c_str(),
                                     macs / 1e9, g32, 100 * g32 / fma);
        for (size_t k = 1; k < p.precs.size() && s < p.rows[k].size(); ++k) {
            const double g = 2 * macs / median_of(p.rows[k][s].t.s) * 1e-9;
            const bool int8 = p.precs[k] == nn::Precision::int8;
            const double peak = int8 ? vnni_peak : bf16_peak;
            line += strprintf("; %s %.0f G%s/s = %.0f %% of the FMA peak, %.0f %% of the %s dot-product peak",
                              nn::precision_name(p.precs[k]), g, int8 ? "OP" : "FLOP", 100 * g / fma,
                              peak > 0 ? 100 * g / peak : 0.0, nn::precision_name(p.precs[k]));
        }
        std::printf("%s\n", line.c_str());
    }
    std::string boxes = "  detections:";
    for (size_t k = 0; k < p.precs.size(); ++k)
        boxes += strprintf("%s %s %zu boxes", k ? "," : "", nn::precision_name(p.precs[k]), p.boxes[k]);
    std::printf("%s\n", boxes.c_str());
}

// Training-mode forward + loss, and backward, per repetition (gradients land in the ParamStore).
// `profile` receives the backward time per op of the timed repetitions.
std::array<Timer, 3> time_train(det::Detector3D& model, const det::Batch& batch, int reps, RateSamples* rates,
                                std::vector<double>* faults, std::vector<OpTime>* profile) {
    BackwardProfile prof;
    model.module().train();
    std::array<Timer, 3> t;  // forward+loss, backward, total
    for (int r = 0; r < reps + 1; ++r) {
        model.module().zero_grad();
        const long f0 = minor_faults();
        const double t0 = now_s();
        det::LossTerms l = model.training_loss(batch);
        const double t1 = now_s();
        if (r == 0) {
            BackwardProfile warm_up;  // kept out of `prof`
            backward(l.total);
            continue;
        }
        backward(l.total);
        const double t2 = now_s();
        t[0].s.push_back(t1 - t0), t[1].s.push_back(t2 - t1), t[2].s.push_back(t2 - t0);
        faults->push_back(double(minor_faults() - f0));
        rates->sample();
    }
    *profile = prof.by_time();
    return t;
}

// The same-run dense ceiling: the BEV backbone + head MACs (map = VoxelBackBone8x's output, anchors per
// location x (classes + 7 + direction bins) head outputs) at the best oneDNN 3x3-conv rate of this run (the
// samples interleaved with the timings and one more measurement now).
struct Ceiling {
    int64_t H = 0, W = 0, head_out = 0;
    double macs = 0, conv_gflops = 0, ms = 0;
    double end_gflops = 0, end_ms = 0;  // from the end-of-run measurement alone (the earlier method)
};
Ceiling dense_ceiling(const det::DetectorConfig& cfg, int reps, const RateSamples& rates) {
    Ceiling c;
    const sparse::Int3 map = det::VoxelBackBone8x::output_shape(det::grid_info(cfg).sparse_shape());  // (z, y, x)
    c.H = map[1], c.W = map[2];
    int64_t anchors = 0;
    for (const auto& g : cfg.model.dense_head.anchor_generator_config)
        anchors += int64_t(g.anchor_sizes.size() * g.anchor_rotations.size() * g.anchor_bottom_heights.size());
    c.head_out = anchors * (int64_t(cfg.class_names.size()) + 7 + cfg.model.dense_head.num_dir_bins);
    c.macs = dense_2d_macs(cfg, c.H, c.W, c.head_out);
    c.end_gflops = c.conv_gflops = bench::onednn_conv_gflops(std::max(3, reps));
    for (double g : rates.gflops) c.conv_gflops = std::max(c.conv_gflops, g);
    c.end_ms = c.end_gflops > 0 ? 1e3 * 2 * c.macs / (c.end_gflops * 1e9) : 0;
    c.ms = c.conv_gflops > 0 ? 1e3 * 2 * c.macs / (c.conv_gflops * 1e9) : 0;
    return c;
}

// benchmarks/dense_bev_torch.py on the same BEV shapes, tuned (docs/performance.md); {fwd_ms, train_ms} or {}.
std::vector<double> run_torch(const app::Args& a, const det::DetectorConfig& cfg, int64_t H, int64_t W,
                              int64_t head_out, int reps) {
    const auto& b = cfg.model.backbone_2d;
    auto join = [](const std::vector<int>& v) {
        std::string s;
        for (int x : v) s += (s.empty() ? "" : ",") + std::to_string(x);
        return s;
    };
    const std::string out = "/tmp/lsf_bench_detector_torch." + std::to_string(getpid()) + ".txt";
    const std::string env = "OMP_NUM_THREADS=" + std::to_string(omp_get_max_threads()) +
                            " OMP_PROC_BIND=close OMP_PLACES=cores OPENBLAS_NUM_THREADS=1 OPENBLAS_CORETYPE=SkylakeX"
                            " GLIBC_TUNABLES=glibc.malloc.mmap_threshold=4294967296:glibc.malloc.trim_threshold="
                            "4294967296";
    const std::string cmd = env + " " + a.str("--python", "/usr/bin/python3") + " " + LSF_SOURCE_DIR +
                            "/benchmarks/dense_bev_torch.py --in-channels " +
                            std::to_string(cfg.model.map_to_bev.num_bev_features) + " --height " + std::to_string(H) +
                            " --width " + std::to_string(W) + " --layer-nums " + join(b.layer_nums) +
                            " --layer-strides " + join(b.layer_strides) + " --num-filters " + join(b.num_filters) +
                            " --upsample-strides " + join(b.upsample_strides) + " --num-upsample-filters " +
                            join(b.num_upsample_filters) + " --head-out " + std::to_string(head_out) + " --reps " +
                            std::to_string(reps) + " --out " + out + " > " + out + ".log 2>&1";
    std::printf("running the PyTorch peer (benchmarks/dense_bev_torch.py) ...\n");
    std::fflush(stdout);
    const int rc = std::system(cmd.c_str());
    std::ifstream f(out);
    double fwd = 0, train = 0;
    if (rc != 0 || !(f >> fwd >> train)) {
        std::printf("  PyTorch peer unavailable (exit %d; see %s.log)\n", rc, out.c_str());
        return {};
    }
    fs::remove(out), fs::remove(out + ".log");
    return {fwd, train};
}

// --inference-child: model + one test frame + reps + 1 eval forwards, nothing else in the process;
// prints one line for the parent: VmHWM, allocator peak and VmRSS before the first forward, in MB.
int run_inference_child(const det::DetectorConfig& cfg, const std::string& root, const std::string& frame, int reps) {
    Rng init(0);
    std::unique_ptr<det::Detector3D> model = det::build_detector(cfg, init);
    model->module().eval();
    det::DetectionDataset test_set(cfg, root, false, lsf::kAllFrames);
    int64_t idx = 0;
    while (!frame.empty() && idx < test_set.size() && test_set.frame_id(idx) != frame) ++idx;
    LSF_CHECK(idx < test_set.size(), "bench detector: frame %s not in %s", frame.c_str(), root.c_str());
    det::Batch batch;
    batch.frames.push_back(test_set.get_item(idx, 0, 0));
    const double before = bench::status_mb("VmRSS:");
    allocator_reset_peak();
    for (int r = 0; r < reps + 1; ++r) model->predict(batch);
    std::printf("LSF_INFERENCE_CHILD %.1f %.1f %.1f\n", bench::peak_rss_mb(),
                double(allocator_stats().peak_in_use) / 1048576.0, before);
    return 0;
}

// Runs the child above on the same config, input and threads; {VmHWM, tensors, RSS before} or {}.
std::vector<double> inference_memory_child(const app::Args& a, const std::string& root, int reps) {
    auto q = [](const std::string& v) { return "'" + v + "'"; };
    std::string cmd = q(fs::read_symlink("/proc/self/exe").string()) + " bench detector --inference-child --cfg " +
                      q(a.str("--cfg")) + " --data " + q(root) + " --reps " + std::to_string(reps) + " --threads " +
                      std::to_string(omp_get_max_threads());
    if (a.has("--frame")) cmd += " --frame " + q(a.str("--frame"));
    FILE* p = popen(cmd.c_str(), "r");
    if (!p) return {};
    char line[512];
    std::vector<double> v;
    while (std::fgets(line, sizeof line, p)) {
        double hwm = 0, tensors = 0, before = 0;
        if (std::sscanf(line, "LSF_INFERENCE_CHILD %lf %lf %lf", &hwm, &tensors, &before) == 3)
            v = {hwm, tensors, before};
    }
    return pclose(p) == 0 ? v : std::vector<double>{};
}

// Timing only: no augmentation (gt_sampling needs a database), the frame as read.
det::DetectorConfig bench_config(const std::string& path) {
    det::DetectorConfig cfg = det::load_config(path);
    cfg.data_config.data_augmentor.disable_aug_list.clear();
    for (const auto& c : cfg.data_config.data_augmentor.aug_config_list)
        cfg.data_config.data_augmentor.disable_aug_list.push_back(c.name);
    return cfg;
}

std::string load_average() {  // /proc/loadavg's first three fields
    std::ifstream f("/proc/loadavg");
    std::string a, b, c;
    f >> a >> b >> c;
    return a + " " + b + " " + c;
}

// --vs-cfg: A (--cfg) and B interleaved on the same frame (apps/bench/detector_scaling.h).
int run_vs_cfg(const app::Args& a, const det::DetectorConfig& cfg_a, const std::string& root, const std::string& what,
               int reps) {
    const det::DetectorConfig cfg_b = bench_config(a.str("--vs-cfg"));
    const std::string load0 = load_average();
    const double fma0 = bench::fma_peak_gflops(0.5);
    Rng init(0);
    std::unique_ptr<det::Detector3D> ma = det::build_detector(cfg_a, init), mb = det::build_detector(cfg_b, init);
    const det::DetectionDataset da(cfg_a, root, false, lsf::kAllFrames), db(cfg_b, root, false, lsf::kAllFrames);
    int64_t idx = 0;
    if (a.has("--frame"))
        for (idx = 0; idx < da.size() && da.frame_id(idx) != a.str("--frame"); ++idx) {
        }
    LSF_CHECK(idx < da.size(), "bench detector: frame %s not in %s", a.str("--frame", "").c_str(), root.c_str());
    det::Batch ba, bb;
    ba.frames.push_back(da.get_item(idx, 0, 0));
    bb.frames.push_back(db.get_item(idx, 0, 0));
    std::printf("lsf bench detector --vs-cfg: %s, frame %s, %d threads, %d repetitions, load average %s\n"
                "  A %s (%s): %lld points, %lld voxels\n  B %s (%s): %lld points, %lld voxels\n", what.c_str(),
                da.frame_id(idx).c_str(), omp_get_max_threads(), reps, load0.c_str(), a.str("--cfg").c_str(),
                cfg_a.model.name.c_str(), (long long)(ba.frames[0].points.size() / cfg_a.data_config.point_feature_encoding.used_feature_list.size()),
                (long long)ba.frames[0].voxels.num_voxels, a.str("--vs-cfg").c_str(), cfg_b.model.name.c_str(),
                (long long)(bb.frames[0].points.size() / cfg_b.data_config.point_feature_encoding.used_feature_list.size()), (long long)bb.frames[0].voxels.num_voxels);
    const bench::AbDetectors r = bench::ab_detectors(*ma, ba, *mb, bb, reps);
    auto cell = [](const std::vector<double>& v) {
        const bench::Spread s = bench::spread_of(v);
        return strprintf("%8.1f [%7.1f - %7.1f]", 1e3 * s.median, 1e3 * s.min, 1e3 * s.max);
    };
    bench::Report rep;
    rep.begin();
    rep.kv("config", a.str("--cfg")), rep.kv("vs_config", a.str("--vs-cfg")), rep.kv("input", what);
    rep.kv("frame", da.frame_id(idx)), rep.kv("threads", double(omp_get_max_threads())), rep.kv("reps", double(reps));
    rep.kv("load_average_start", load0);
    std::printf("\neval forward, interleaved A B A B (median [min - max] ms over %d repetitions each)\n", reps);
    for (const auto* side : {&r.a, &r.b}) {
        const char* tag = side == &r.a ? "A" : "B";
        std::printf("  %s %s\n", tag, (side == &r.a ? a.str("--cfg") : a.str("--vs-cfg")).c_str());
        for (const auto& st : side->stages) {
            std::printf("    %-20s %s\n", st.first.c_str(), cell(st.second).c_str());
            rep.kv(std::string(tag) + "_forward_median_ms/" + st.first, 1e3 * bench::spread_of(st.second).median);
        }
        const bench::Spread tot = bench::spread_of(side->stages.empty() ? std::vector<double>{} : side->stages.back().second);
        rep.kv(std::string(tag) + "_forward_min_ms", 1e3 * tot.min), rep.kv(std::string(tag) + "_forward_max_ms", 1e3 * tot.max);
    }
    std::printf("  forward A / B per repetition: %.2f [%.2f - %.2f]\n", r.ratio.median, r.ratio.min, r.ratio.max);
    rep.kv("forward_a_over_b_median", r.ratio.median), rep.kv("forward_a_over_b_min", r.ratio.min);
    rep.kv("forward_a_over_b_max", r.ratio.max);
    for (const auto* side : {&r.a, &r.b}) {
        if (side->fps.empty()) continue;
        const char* tag = side == &r.a ? "A" : "B";
        const bench::Spread sh = bench::spread_of(side->fps_share);
        std::printf("  %s: FPS of %lld keypoints from %lld points (VoxelSetAbstraction::sample_keypoints alone, after "
                    "each forward): %s ms, %.1f %% [%.1f - %.1f] of the forward (target <= 5 %%)\n", tag,
                    (long long)side->keypoints, (long long)side->fps_points, cell(side->fps).c_str(), 100 * sh.median,
                    100 * sh.min, 100 * sh.max);
        rep.kv(std::string(tag) + "_fps_keypoints", double(side->keypoints));
        rep.kv(std::string(tag) + "_fps_points", double(side->fps_points));
        rep.kv(std::string(tag) + "_fps_median_ms", 1e3 * bench::spread_of(side->fps).median);
        rep.kv(std::string(tag) + "_fps_share_median", sh.median), rep.kv(std::string(tag) + "_fps_share_min", sh.min);
        rep.kv(std::string(tag) + "_fps_share_max", sh.max);
    }
    const double fma1 = bench::fma_peak_gflops(0.5);
    const std::string load1 = load_average();
    std::printf("load average at the end %s; FMA calibration start %.1f / end %.1f GFLOP/s (%s)\n", load1.c_str(), fma0,
                fma1, std::fabs(fma1 - fma0) > 0.1 * fma0 ? "DIFFERS > 10 %: the load changed, trust the ratios" : "stable");
    rep.kv("load_average_end", load1), rep.kv("fma_start_gflops", fma0), rep.kv("fma_end_gflops", fma1);
    if (a.has("--json")) rep.write(a.str("--json"));
    if (root.rfind("/tmp/lsf_bench_detector.", 0) == 0) fs::remove_all(root);
    return 0;
}

int run_bench_detector(int argc, char** argv) {
    app::Args a(argc, argv, {"--cfg", "--data", "--frame", "--reps", "--json", "--threads", "--python", "--candidates",
                 "--precision", "--sweep-points", "--sweep-profiles", "--ab-rounds", "--vs-cfg", "--train-precision"},
                {"--no-backward", "--no-torch", "--inference-child", "--lsf", "--help", "--sweep", "--threads-scaling"});
    if (a.has("--help")) return std::printf("%s", kUsage), 0;
    app::set_threads(a);
    const nn::Precision cmp_precision = app::precision_option(a);
    const bool compare = cmp_precision != nn::Precision::f32, int8 = cmp_precision == nn::Precision::int8;
    std::vector<nn::Precision> precs{nn::Precision::f32};  // int8 runs beside bf16 where the CPU has it
    if (cmp_precision == nn::Precision::bf16 || (int8 && cpu_has_avx512_bf16())) precs.push_back(nn::Precision::bf16);
    if (int8) precs.push_back(nn::Precision::int8);
    const bool train_compare = nn::parse_precision(a.str("--train-precision", "f32")) == nn::Precision::bf16;
    if (train_compare) require_avx512_bf16("--train-precision bf16");
    const int reps = int(a.integer("--reps", 3, 1, 1000000));
    det::DetectorConfig cfg = bench_config(a.str("--cfg"));
    const bool sweep = a.has("--sweep"), scaling = a.has("--threads-scaling");
    if (sweep)  // the sweep's large end exceeds the test-time cap (OpenPCDet KITTI: 40000)
        for (auto& dp : cfg.data_config.data_processor) dp.max_number_of_voxels.test = 1 << 24;
    for (const char* o : {"--lsf", "--sweep", "--threads-scaling", "--ab-rounds", "--precision"})
        LSF_CHECK(!a.has("--vs-cfg") || !a.has(o), "bench detector: --vs-cfg runs alone (the eval forwards of two "
                  "configs); drop %s", o);
    std::string what;
    const std::string root = input_root(a, &what);
    if (a.has("--inference-child")) return run_inference_child(cfg, root, a.str("--frame", ""), reps);
    if (a.has("--vs-cfg")) return run_vs_cfg(a, cfg, root, what, reps);
    if (a.has("--lsf")) {
        KittiDatasetOptions ko;
        ko.split = kAllFrames;
        const KittiDataset frames(root, ko);
        int64_t i = 0;
        while (a.has("--frame") && i < frames.size() && frames.id(i) != a.str("--frame")) ++i;
        LSF_CHECK(i < frames.size(), "bench detector: frame %s not in %s", a.str("--frame", "").c_str(), root.c_str());
        return app::run_lsf_bench(cfg, root, what, i, reps, a.str("--candidates", "64,32,16^"));
    }
    const std::vector<double> child_mem =
        sweep || scaling || train_compare ? std::vector<double>{} : inference_memory_child(a, root, reps);
    const double fma0 = bench::fma_peak_gflops(0.5), bf16_peak0 = compare ? bench::bf16_dot_peak_gflops(0.5) : 0;
    const double vnni_peak0 = int8 ? bench::vnni_dot_peak_gops(0.5) : 0;

    Rng init(0);
    std::unique_ptr<det::Detector3D> model = det::build_detector(cfg, init);
    nn::ParamStore store(model->module());  // parameters in one arena, gradients in its mirror (as training)
    det::DetectionDataset test_set(cfg, root, false, lsf::kAllFrames), train_set(cfg, root, true, lsf::kAllFrames);
    int64_t idx = 0;
    if (a.has("--frame"))
        for (idx = 0; idx < test_set.size() && test_set.frame_id(idx) != a.str("--frame"); ++idx) {
        }
    LSF_CHECK(idx < test_set.size(), "bench detector: frame %s not in %s", a.str("--frame", "").c_str(), root.c_str());
    det::Batch batch, train_batch;
    double tv0 = now_s();
    batch.frames.push_back(test_set.get_item(idx, 0, 0));
    const double load_ms = 1e3 * (now_s() - tv0);
    train_batch.frames.push_back(train_set.get_item(idx, 0, 0));
    std::printf("lsf bench detector: %s (%s), %s, frame %s: %lld points, %lld voxels (test), %lld (train), "
                "%d threads, %d reps\n", a.str("--cfg").c_str(), cfg.model.name.c_str(), what.c_str(),
                test_set.frame_id(idx).c_str(), (long long)(batch.frames[0].points.size() / 4),
                (long long)batch.frames[0].voxels.num_voxels, (long long)train_batch.frames[0].voxels.num_voxels,
                omp_get_max_threads(), reps);

    if (train_compare) {  // the f32 / bf16 training comparison alone (apps/bench/train_precision.h)
        bench::Report rep;
        rep.begin();
        rep.kv("config", a.str("--cfg")), rep.kv("threads", double(omp_get_max_threads()));
        const std::string load0 = load_average();
        bench::train_precision_ab(*model, train_batch, reps, &rep);
        const double fma1 = bench::fma_peak_gflops(0.5);
        const std::string load1 = load_average();
        std::printf("load average start %s / end %s; FMA calibration start %.1f / end %.1f GFLOP/s (%s)\n",
                    load0.c_str(), load1.c_str(), fma0, fma1,
                    std::fabs(fma1 - fma0) > 0.1 * fma0 ? "DIFFERS > 10 %: the load changed, trust the ratios" : "stable");
        rep.kv("load_average_start", load0), rep.kv("load_average_end", load1);
        rep.kv("fma_start_gflops", fma0), rep.kv("fma_end_gflops", fma1);
        if (a.has("--json")) rep.write(a.str("--json"));
        if (root.rfind("/tmp/lsf_bench_detector.", 0) == 0) fs::remove_all(root);
        return 0;
    }
    if (sweep || scaling) {  // the scaling reports alone (apps/bench/detector_scaling.h)
        bench::Report rep;
        rep.begin();
        rep.kv("config", a.str("--cfg"));
        rep.kv("threads", double(omp_get_max_threads()));
        rep.kv("fma_start_gflops", fma0);
        if (scaling) bench::threads_scaling(*model, batch, train_batch, reps, 2, !a.has("--no-backward"), &rep);
        if (sweep) {
            const Ceiling c = dense_ceiling(cfg, reps, RateSamples{});
            std::string real = std::string(LSF_SOURCE_DIR) + "/../shared/data/real/kitti_openpcdet_pr653/training/velodyne";
            if (a.has("--data")) real = a.str("--data") + "/training/velodyne";
            bench::detector_sweep(*model, test_set, c.macs, real, reps, int(a.integer("--sweep-points", 0, 0, 1000)),
                                  int(a.integer("--sweep-profiles", 0, 0, 1000)), fma0, &rep);
            std::printf("  dense ceiling (oneDNN 3x3-conv rate %.0f GFLOP/s, not the FMA peak): %.1f ms\n",
                        c.conv_gflops, c.ms);
            rep.kv("dense_ceiling_ms", c.ms), rep.kv("onednn_conv3x3_gflops", c.conv_gflops);
        }
        const double fma1 = bench::fma_peak_gflops(0.5);
        std::printf("FMA calibration start %.1f / end %.1f GFLOP/s (%s)\n", fma0, fma1,
                    std::fabs(fma1 - fma0) > 0.1 * fma0 ? "DIFFERS > 10 %: discard this run" : "stable");
        rep.kv("fma_end_gflops", fma1);
        if (a.has("--json")) rep.write(a.str("--json"));
        if (root.rfind("/tmp/lsf_bench_detector.", 0) == 0) fs::remove_all(root);
        return 0;
    }
    allocator_reset_peak();
    size_t boxes = 0;
    RateSamples fwd_rates, train_rates;
    std::vector<double> fwd_faults, train_faults;
    PrecisionRows prec;
    if (int8) app::calibrate_int8(*model, {&batch}, "the benchmark frame");
    if (compare) prec = time_forward_precisions(*model, batch, precs, reps, &fwd_rates, &fwd_faults), boxes = prec.boxes[0];
    const std::vector<StageRow> fwd =
        compare ? prec.rows[0] : time_forward(*model, batch, reps, &boxes, &fwd_rates, &fwd_faults);
    const double infer_peak_mb = double(allocator_stats().peak_in_use) / 1048576.0, infer_rss = bench::peak_rss_mb();
    std::printf("\nforward (eval, batch 1; read + voxelise %.1f ms, %zu boxes; %.0f minor page faults per repetition, "
                "median)   min ms   median ms\n", load_ms, boxes, median_of(fwd_faults));
    for (const StageRow& r : fwd) std::printf("  %-34s %8.1f %10.1f\n", r.name.c_str(), r.t.min_ms(), r.t.med_ms());
    if (child_mem.size() == 3)
        std::printf("peak memory of inference (a process with only the model, the frame and %d forwards): tensors "
                    "%.0f MB (allocator peak), process RSS %.0f MB (VmHWM; %.0f MB before the first forward)\n",
                    reps + 1, child_mem[1], child_mem[0], child_mem[2]);
    else
        std::printf("peak memory of inference: the child process failed\n");
    const AllocatorStats as = allocator_stats();
    std::printf("  in this process (+ training frame and gradient arena): tensors %.0f MB, VmHWM %.0f MB, allocator "
                "holds %.0f MB (%.0f in use + %.0f cached)\n", infer_peak_mb, infer_rss,
                double(as.bytes_in_use + as.bytes_cached) / 1048576.0, double(as.bytes_in_use) / 1048576.0,
                double(as.bytes_cached) / 1048576.0);

    std::array<Timer, 3> tr{};
    std::vector<OpTime> ops;  // backward time per op
    if (!a.has("--no-backward")) {
        allocator_reset_peak();
        tr = time_train(*model, train_batch, reps, &train_rates, &train_faults, &ops);
        std::printf("\ntraining step (batch 1; %.0f minor page faults per repetition, median)   min ms   median ms\n",
                    median_of(train_faults));
        const char* names[3] = {"forward + loss", "backward", "forward + backward"};
        for (int k = 0; k < 3; ++k) std::printf("  %-32s %8.1f %10.1f\n", names[k], tr[size_t(k)].min_ms(),
                                                tr[size_t(k)].med_ms());
        std::printf("  backward by op (mean ms per repetition):");
        double shown = 0, all = 0;
        for (const OpTime& o : ops) all += o.seconds;
        for (size_t k = 0; k < ops.size() && k < 8; ++k) {
            std::printf("%s %s %.1f (%lld)", k ? "," : "", ops[k].name.c_str(), 1e3 * ops[k].seconds / reps,
                        (long long)(ops[k].calls / reps));
            shown += ops[k].seconds;
        }
        std::printf(", other %.1f\n", 1e3 * (all - shown) / reps);
        std::printf("peak memory of training: tensors %.0f MB, process RSS %.0f MB\n",
                    double(allocator_stats().peak_in_use) / 1048576.0, bench::peak_rss_mb());
    }

    RateSamples all = fwd_rates;
    all.gflops.insert(all.gflops.end(), train_rates.gflops.begin(), train_rates.gflops.end());
    Ceiling c = dense_ceiling(cfg, reps, all);
    // Each repetition against the rate sampled right after it: robust to load changing during the run.
    auto paired = [&](const Timer& t, const RateSamples& r, double factor) {
        std::vector<double> q;
        for (size_t i = 0; i < t.s.size() && i < r.gflops.size(); ++i)
            q.push_back(t.s[i] / (factor * 2 * c.macs / (r.gflops[i] * 1e9)));
        return q.empty() ? 0.0 : median_of(q);
    };
    const double fwd_ms = fwd.back().t.min_ms(), fb_ms = tr[2].s.empty() ? 0 : tr[2].min_ms();
    double bev_head_ms = 0;
    for (const StageRow& r : fwd)
        if (r.name == "backbone_2d" || r.name == "dense_head") bev_head_ms += r.t.med_ms();  // vs the peer's median
    std::printf("\ndense ceiling: %.2f GMAC (BEV backbone + head on %lld x %lld) at the same-run oneDNN 3x3 conv "
                "rate %.0f GFLOP/s = %.0f ms (best of %zu samples interleaved with the timings + %d now)\n",
                c.macs / 1e9, (long long)c.H, (long long)c.W, c.conv_gflops, c.ms, all.gflops.size(), std::max(3, reps));
    std::printf("  forward / ceiling = %.2f (target <= 1.3)", c.ms > 0 ? fwd_ms / c.ms : 0.0);
    if (fb_ms > 0) std::printf(", forward+backward / (3 x ceiling) = %.2f (target <= 1.5)", fb_ms / (3 * c.ms));
    std::printf("\n  with the end-of-run rate alone (%.0f GFLOP/s, %.0f ms): forward %.2f", c.end_gflops, c.end_ms,
                c.end_ms > 0 ? fwd_ms / c.end_ms : 0.0);
    if (fb_ms > 0) std::printf(", forward+backward %.2f", fb_ms / (3 * c.end_ms));
    const double fwd_paired = paired(fwd.back().t, fwd_rates, 1.0);
    const double fb_paired = fb_ms > 0 ? paired(tr[2], train_rates, 3.0) : 0.0;
    std::printf("\n  paired with the rate sampled after each repetition (median): forward %.2f", fwd_paired);
    if (fb_ms > 0) std::printf(", forward+backward %.2f", fb_paired);
    std::printf("\n");
    // The physical floor: the same dense MACs at this run's FMA peak (docs/performance.md).
    const double floor_ms = fma0 > 0 ? 1e3 * 2 * c.macs / (fma0 * 1e9) : 0;
    std::printf("FMA-peak floor: the dense %.2f GMAC at %.1f GFLOP/s = %.0f ms; forward %.1f %% of peak (%.2f x floor)",
                c.macs / 1e9, fma0, floor_ms, 100 * floor_ms / fwd_ms, fwd_ms / floor_ms);
    if (fb_ms > 0)
        std::printf(", training step %.1f %% (%.2f x 3 x floor)", 100 * 3 * floor_ms / fb_ms, fb_ms / (3 * floor_ms));
    std::printf("\n  (3-D backbone and ROI-head MACs not counted: the floor is a lower bound)\n");
    std::vector<double> torch;
    if (!a.has("--no-torch") && !a.has("--ab-rounds")) torch = run_torch(a, cfg, c.H, c.W, c.head_out, reps);
    bench::AbResult ab;
    if (!a.has("--no-torch") && a.integer("--ab-rounds", 0, 0, 1000) > 0) {
        ab = bench::ab_dense_peer(*model, batch, int(a.integer("--ab-rounds", 0, 0, 1000)), reps,
                                  [&] { return run_torch(a, cfg, c.H, c.W, c.head_out, reps); });
        if (ab.rounds > 0)
            std::printf("  A B A B, %d rounds: ours %.1f ms (%.1f..%.1f), PyTorch %.1f ms (%.1f..%.1f), PyTorch / ours "
                        "%.2f (%.2f..%.2f) (per-round medians of %d reps)\n", ab.rounds, ab.ours.median, ab.ours.min,
                        ab.ours.max, ab.peer.median, ab.peer.min, ab.peer.max, ab.ratio.median, ab.ratio.min,
                        ab.ratio.max, reps);
    }
    if (!torch.empty())
        std::printf("  PyTorch (tuned) BEV backbone + head: forward %.1f ms vs ours %.1f ms (medians; PyTorch / ours = "
                    "%.2f), forward+backward %.1f ms\n", torch[0], bev_head_ms, torch[0] / bev_head_ms, torch[1]);
    const double fma1 = bench::fma_peak_gflops(0.5);
    if (compare) {
        const double bf16_peak1 = bench::bf16_dot_peak_gflops(0.5);
        const double head_macs = double(c.H * c.W) * double(c.head_out) *
                                 double(std::accumulate(cfg.model.backbone_2d.num_upsample_filters.begin(),
                                                        cfg.model.backbone_2d.num_upsample_filters.end(), 0));
        const double vnni_peak1 = int8 ? bench::vnni_dot_peak_gops(0.5) : 0;
        print_precisions(prec, c.macs - head_macs, head_macs, std::max(fma0, fma1), std::max(bf16_peak0, bf16_peak1),
                         std::max(vnni_peak0, vnni_peak1));
        std::printf("bf16 dot-product peak (vdpbf16ps, 12 chains per thread) start %.1f / end %.1f GFLOP/s\n",
                    bf16_peak0, bf16_peak1);
        if (int8)
            std::printf("int8 dot-product peak (vpdpbusd, 12 chains per thread) start %.1f / end %.1f GOP/s\n",
                        vnni_peak0, vnni_peak1);
    }
    std::printf("FMA calibration start %.1f / end %.1f GFLOP/s (%s)\n", fma0, fma1,
                std::fabs(fma1 - fma0) > 0.1 * fma0 ? "DIFFERS > 10 %: discard this run" : "stable");

    const nn::FusedPathStats fp = nn::fused_path_stats();  // every forward of this process (warm-ups included)
    std::printf("fused paths (nn/fused): inference chain %lld, training chain %lld, fallback (layer by layer) %lld\n",
                (long long)fp.fused_inference, (long long)fp.fused_training, (long long)fp.fallback);

    if (a.has("--json")) {
        bench::Report rep;
        rep.begin();
        rep.kv("config", a.str("--cfg"));
        rep.kv("input", what);
        rep.kv("voxels", double(batch.frames[0].voxels.num_voxels));
        rep.kv("threads", double(omp_get_max_threads()));
        for (const StageRow& r : fwd) rep.kv("forward_min_ms/" + r.name, r.t.min_ms());
        rep.kv("forward_median_ms", fwd.back().t.med_ms());
        if (fb_ms > 0) rep.kv("train_forward_backward_min_ms", fb_ms), rep.kv("train_median_ms", tr[2].med_ms());
        for (const OpTime& o : ops) rep.kv("backward_mean_ms/" + o.name, 1e3 * o.seconds / reps);
        rep.kv("inference_peak_tensor_mb", infer_peak_mb);
        rep.kv("inference_peak_rss_mb_in_process", infer_rss);
        if (child_mem.size() == 3)
            rep.kv("inference_peak_tensor_mb_child", child_mem[1]), rep.kv("inference_peak_rss_mb", child_mem[0]);
        rep.kv("peak_rss_mb", bench::peak_rss_mb());
        rep.kv("dense_gmac", c.macs / 1e9);
        rep.kv("onednn_conv3x3_gflops", c.conv_gflops);
        rep.kv("dense_ceiling_ms", c.ms);
        rep.kv("fma_floor_ms", floor_ms), rep.kv("forward_pct_fma_peak", 100 * floor_ms / fwd_ms);
        if (fb_ms > 0) rep.kv("train_pct_fma_peak", 100 * 3 * floor_ms / fb_ms);
        rep.kv("forward_over_ceiling_paired_median", fwd_paired);
        if (fb_ms > 0) rep.kv("train_over_3x_ceiling_paired_median", fb_paired);
        if (!torch.empty()) rep.kv("torch_bev_head_forward_ms", torch[0]), rep.kv("torch_bev_head_train_ms", torch[1]);
        rep.kv("bev_head_forward_ms", bev_head_ms);
        if (ab.rounds > 0)
            rep.kv("ab_rounds", ab.rounds), rep.kv("ab_torch_over_ours_median", ab.ratio.median),
                rep.kv("ab_torch_over_ours_min", ab.ratio.min), rep.kv("ab_torch_over_ours_max", ab.ratio.max);
        rep.kv("fma_start_gflops", fma0);
        rep.kv("fma_end_gflops", fma1);
        rep.kv("fused_inference", double(fp.fused_inference)), rep.kv("fused_training", double(fp.fused_training));
        rep.kv("fused_fallback", double(fp.fallback));
        for (size_t q = 1; compare && q < prec.precs.size(); ++q) {
            const std::vector<StageRow>&f = prec.rows[0], &o = prec.rows[q];
            const std::string name = nn::precision_name(prec.precs[q]);
            for (size_t k = 0; k < f.size() && k < o.size(); ++k) {
                std::vector<double> ratio;
                for (size_t i = 0; i < f[k].t.s.size() && i < o[k].t.s.size(); ++i)
                    ratio.push_back(f[k].t.s[i] / std::max(o[k].t.s[i], 1e-9));
                rep.kv(name + "_forward_median_ms/" + o[k].name, o[k].t.med_ms());
                if (q == 1) rep.kv("f32_forward_median_ms/" + f[k].name, f[k].t.med_ms());
                rep.kv("f32_over_" + name + "_median/" + f[k].name, ratio.empty() ? 0.0 : median_of(ratio));
            }
        }
        if (compare) rep.kv("bf16_dot_peak_start_gflops", bf16_peak0);
        if (int8) rep.kv("vnni_dot_peak_start_gops", vnni_peak0);
        rep.write(a.str("--json"));
    }
    if (root.rfind("/tmp/lsf_bench_detector.", 0) == 0) fs::remove_all(root);
    return 0;
}

}  // namespace

LSF_COMMAND("bench detector", "per-stage forward / training-step times, peak memory, dense ceiling, PyTorch peer",
            run_bench_detector);
