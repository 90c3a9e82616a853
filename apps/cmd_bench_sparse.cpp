// `lsf bench sparse`: the sparse engine on VoxelBackBone8x (docs/detectors.md) over real KITTI frames
// (../shared/data/real/*/training/velodyne/*.bin; synthetic scene otherwise), following docs/performance.md:
// FMA calibration at start and end, warm-up, min/median of repetitions, per layer kernel-map build,
// forward, backward (dX + dW), useful GFLOP/s (active pairs only), oneDNN matmul at the same
// per-offset shapes, peak memory, the whole backbone forward, a voxel-count sweep, and the PyTorch
// index_select->mm->index_add_ peer (benchmarks/sparse_torch.py) on the same exported maps.
#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <dirent.h>
#include <fstream>
#include <functional>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "apps/bench/bench_util.h"
#include "apps/bench/fma_peak.h"
#include "apps/bench/scaling.h"
#include "apps/bench/sweep_sources.h"
#include "apps/bench/sparse_bench.h"
#include "apps/cli.h"
#include "detectors/config/grid_info.h"
#include "detectors/datasets/processor/data_processor.h"
#include "lib/core/check.h"
#include "lib/core/clock.h"
#include "lib/sparse/conv_kernels.h"
#include "lib/sparse/feature_kernels.h"
#include "lib/sparse/kernel_map.h"
#include "lib/sparse/voxelize.h"

namespace {
using namespace lsf::sparse;
using namespace lsf::bench;
using lsf::now_s;

// The voxeliser of the default config (OpenPCDet's KITTI SECOND: range [0,-40,-3,70.4,40,1], voxel
// [0.05,0.05,0.1], 5 points, 16k / 40k voxels).
VoxelConfig kitti_voxels() {
    const lsf::det::DetectorConfig cfg;
    return lsf::det::voxel_config(cfg, lsf::det::grid_info(cfg));
}


// One conv layer of VoxelBackBone8x: the map it uses, channels and its indice_key.
struct LayerSpec {
    const char* name;
    const char* key;   // spconv indice_key
    bool subm;
    ConvGeometry geom;
    int cin, cout;
};

std::vector<LayerSpec> backbone8x(int c_in) {
    const ConvGeometry s1{{3, 3, 3}, {1, 1, 1}, {1, 1, 1}}, s2{{3, 3, 3}, {2, 2, 2}, {1, 1, 1}},
        s2p011{{3, 3, 3}, {2, 2, 2}, {0, 1, 1}}, out{{3, 1, 1}, {2, 1, 1}, {0, 0, 0}};
    return {{"conv_input", "subm1", true, s1, c_in, 16}, {"conv1.0", "subm1", true, s1, 16, 16},
            {"conv2.0", "spconv2", false, s2, 16, 32},   {"conv2.1", "subm2", true, s1, 32, 32},
            {"conv2.2", "subm2", true, s1, 32, 32},      {"conv3.0", "spconv3", false, s2, 32, 64},
            {"conv3.1", "subm3", true, s1, 64, 64},      {"conv3.2", "subm3", true, s1, 64, 64},
            {"conv4.0", "spconv4", false, s2p011, 64, 64}, {"conv4.1", "subm4", true, s1, 64, 64},
            {"conv4.2", "subm4", true, s1, 64, 64},      {"conv_out", "spconv_down2", false, out, 64, 128}};
}

// The built network: per layer its map (shared by key) and input/output row counts.
struct Net {
    std::vector<LayerSpec> layers;
    std::vector<const KernelMap*> maps;  // per layer
    std::vector<std::unique_ptr<KernelMap>> owned;
    std::vector<double> map_seconds;     // per layer: build time of its map if this layer builds it
    std::vector<std::vector<int32_t>> level_coords;
    GridShape final_shape;
};

// Build every kernel map of the backbone from level-0 coordinates (what one forward pass does).
Net build_net(const std::vector<int32_t>& coords, const GridShape& shape, int c_in) {
    Net net;
    net.layers = backbone8x(c_in);
    std::vector<int32_t> cur = coords;
    GridShape cs = shape;
    const KernelMap* subm = nullptr;
    std::string subm_key;
    for (const LayerSpec& l : net.layers) {
        double t0 = now_s();
        if (l.subm) {
            if (subm_key != l.key) {
                net.owned.push_back(std::make_unique<KernelMap>(
                    kernel_map_subm(cur.data(), int64_t(cur.size() / 4), cs, l.geom.ksize)));
                subm = net.owned.back().get();
                subm_key = l.key;
                net.map_seconds.push_back(now_s() - t0);
            } else {
                net.map_seconds.push_back(0);
            }
            net.maps.push_back(subm);
        } else {
            std::vector<int32_t> next;
            net.owned.push_back(std::make_unique<KernelMap>(
                kernel_map_conv(cur.data(), int64_t(cur.size() / 4), cs, l.geom, &next)));
            net.map_seconds.push_back(now_s() - t0);
            net.maps.push_back(net.owned.back().get());
            net.level_coords.push_back(cur);
            cur.swap(next);
            cs = conv_output_shape(cs, l.geom);
        }
    }
    net.level_coords.push_back(cur);
    net.final_shape = cs;
    return net;
}

double layer_flops(const LayerSpec& l, const KernelMap& m) {
    return 2.0 * double(m.total_pairs()) * l.cin * l.cout;
}

// Weights and ping-pong feature buffers of the whole-backbone forward, made once outside the
// timed region (as a model's parameters and the caching allocator's blocks would be).
struct Workspace {
    std::vector<std::vector<float>> w;  // per layer (K, cin, cout)
    std::vector<float> x, y, gamma, beta, rm, rv, mean, invstd;
};

Workspace make_workspace(int c_in) {
    Workspace ws;
    const std::vector<LayerSpec> layers = backbone8x(c_in);
    for (size_t i = 0; i < layers.size(); ++i)
        ws.w.push_back(random_weights(layers[i].geom.volume(), layers[i].cin, layers[i].cout, uint32_t(i)));
    ws.gamma.assign(128, 1.f);
    ws.beta.assign(128, 0.f);
    ws.rm.assign(128, 0.f);
    ws.rv.assign(128, 1.f);
    ws.mean.resize(128);
    ws.invstd.resize(128);
    return ws;
}

// Whole backbone forward: maps + every conv + BN/ReLU (eval), from level-0 features.
double backbone_forward(const std::vector<float>& feat0, const std::vector<int32_t>& coords, const GridShape& shape,
                        int c_in, Workspace& ws) {
    ws.x.reserve(std::max(ws.x.capacity(), coords.size() / 4 * 128));
    ws.y.reserve(std::max(ws.y.capacity(), coords.size() / 4 * 128));
    double t0 = now_s();
    Net net = build_net(coords, shape, c_in);
    ws.x.assign(feat0.begin(), feat0.end());
    for (size_t i = 0; i < net.layers.size(); ++i) {
        const LayerSpec& l = net.layers[i];
        const KernelMap& m = *net.maps[i];
        ws.y.resize(size_t(m.n_out) * l.cout);
        sconv_forward(ws.x.data(), l.cin, ws.w[i].data(), l.cout, pair_view(m), ws.y.data());
        bn_relu_forward(ws.y.data(), m.n_out, l.cout, ws.gamma.data(), ws.beta.data(), ws.rm.data(), ws.rv.data(),
                        false, 0.01, 1e-3, ws.mean.data(), ws.invstd.data(), ws.y.data());
        ws.x.swap(ws.y);
    }
    return now_s() - t0;
}

struct LayerResult {
    double map_min = 0, fwd_min = 0, fwd_med = 0, bwd_min = 0, bwd_med = 0, gemm_min = 0, flops = 0;
    int64_t n_in = 0, n_out = 0, pairs = 0, map_bytes = 0, feature_bytes = 0;
    double torch_fwd = 0, torch_bwd = 0, max_dy = -1, max_dx = -1, max_dw = -1;
};

std::vector<LayerResult> time_layers(const Net& net, int reps, std::vector<LayerData>* data) {
    std::vector<LayerResult> res(net.layers.size());
    data->clear();
    for (size_t i = 0; i < net.layers.size(); ++i) {
        const LayerSpec& l = net.layers[i];
        const KernelMap& m = *net.maps[i];
        LayerData d = make_layer_data(m, l.cin, l.cout, uint32_t(17 + i));
        const PairView v = pair_view(m);
        LayerResult& r = res[i];
        r.n_in = m.n_in;
        r.n_out = m.n_out;
        r.pairs = m.total_pairs();
        r.flops = layer_flops(l, m);
        r.map_bytes = int64_t((m.in.size() + m.out.size()) * 4 + m.start.size() * 8);
        r.feature_bytes = int64_t(4 * (m.n_in * l.cin + m.n_out * l.cout));
        std::vector<double> tf, tb;
        for (int it = 0; it < reps + 2; ++it) {  // interleave forward and backward, 2 warm-ups
            double t0 = now_s();
            sconv_forward(d.x.data(), l.cin, d.w.data(), l.cout, v, d.y.data());
            double t1 = now_s();
            sconv_backward_input(d.gy.data(), l.cout, d.w.data(), l.cin, v, d.dx.data());
            sconv_backward_weight(d.x.data(), l.cin, d.gy.data(), l.cout, v, d.dw.data());
            double t2 = now_s();
            if (it >= 2) {
                tf.push_back(t1 - t0);
                tb.push_back(t2 - t1);
            }
        }
        r.fwd_min = min_of(tf);
        r.fwd_med = median_of(tf);
        r.bwd_min = min_of(tb);
        r.bwd_med = median_of(tb);
        r.gemm_min = onednn_offset_gemm_seconds(m, l.cin, l.cout, reps);
        data->push_back(std::move(d));
    }
    return res;
}

// Kernel-map build times per layer (min over reps), the whole net rebuilt each time.
void time_maps(const std::vector<int32_t>& coords, const GridShape& shape, int c_in, int reps,
               std::vector<LayerResult>* res) {
    std::vector<std::vector<double>> t(res->size());
    for (int it = 0; it < reps + 1; ++it) {
        Net n = build_net(coords, shape, c_in);
        if (it == 0) continue;
        for (size_t i = 0; i < t.size(); ++i) t[i].push_back(n.map_seconds[i]);
    }
    for (size_t i = 0; i < t.size(); ++i) (*res)[i].map_min = min_of(t[i]);
}


// ---------------- input frames ----------------
struct Frame {
    std::vector<float> points;  // (n, 4) x y z intensity
    int64_t n = 0;
    std::string source;
};

std::string default_data_dir() { return std::string(LSF_SOURCE_DIR) + "/../shared/data/real"; }

std::vector<std::string> velodyne_files(const std::string& root) {
    std::vector<std::string> out;
    if (DIR* d = opendir(root.c_str())) {
        while (dirent* e = readdir(d)) {
            std::string n = e->d_name;
            if (n[0] == '.') continue;
            std::string dir = root + "/" + n + "/training/velodyne";
            if (DIR* v = opendir(dir.c_str())) {
                while (dirent* f = readdir(v)) {
                    std::string fn = f->d_name;
                    if (fn.size() > 4 && fn.substr(fn.size() - 4) == ".bin") out.push_back(dir + "/" + fn);
                }
                closedir(v);
            }
        }
        closedir(d);
    }
    std::sort(out.begin(), out.end());
    // Full scans first (the PointPillars demo frame is FOV-cropped "velodyne_reduced").
    std::stable_partition(out.begin(), out.end(), [](const std::string& s) { return s.find("pr653") != s.npos; });
    return out;
}

Frame read_bin(const std::string& path) {
    std::ifstream f(path, std::ios::binary | std::ios::ate);
    LSF_CHECK(f.good(), "cannot open %s", path.c_str());
    const std::streamsize bytes = f.tellg();
    LSF_CHECK(bytes % 16 == 0, "%s: %lld bytes is not a multiple of 16 (N x 4 float32)", path.c_str(),
              (long long)bytes);
    Frame fr;
    fr.n = bytes / 16;
    fr.points.resize(size_t(fr.n) * 4);
    f.seekg(0);
    f.read(reinterpret_cast<char*>(fr.points.data()), bytes);
    fr.source = path.substr(path.rfind("real/") == std::string::npos ? 0 : path.rfind("real/") + 5);
    return fr;
}

// A synthetic KITTI-like scene when no real data is present: ground plane rings plus box walls.
Frame synthetic_frame() {
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(0.f, 1.f);
    Frame fr;
    for (int beam = 0; beam < 64; ++beam) {
        const float elev = -0.43f + 0.0068f * float(beam);  // -24.9..+2 degrees
        for (int az = 0; az < 1800; ++az) {
            const float a = 6.2831853f * float(az) / 1800.f;
            float r = elev < -0.02f ? 1.73f / -std::tan(elev) : 60.f;
            if (u(rng) < 0.3f) r = std::min(r, 5.f + 40.f * u(rng));  // obstacles
            fr.points.insert(fr.points.end(), {r * std::cos(a), r * std::sin(a), r * std::tan(elev), u(rng)});
        }
    }
    fr.n = int64_t(fr.points.size() / 4);
    fr.source = "synthetic (no real data found)";
    return fr;
}

Frame load_frame(const std::string& root, int index) {
    std::vector<std::string> files = velodyne_files(root);
    if (files.empty()) return synthetic_frame();
    return read_bin(files[size_t(std::min<int>(index, int(files.size()) - 1))]);
}

// ---------------- the PyTorch peer ----------------
std::vector<std::string> net_layer_names(const std::vector<LayerSpec>& layers) {
    std::vector<std::string> n;
    for (const LayerSpec& l : layers) n.push_back(l.name);
    return n;
}

// max |a - b| / max |b|: the peer's outputs against ours, relative to their scale.
double max_rel_diff(const std::vector<float>& a, const std::vector<float>& b) {
    double m = 0, s = 0;
    for (size_t i = 0; i < a.size() && i < b.size(); ++i) {
        m = std::max(m, double(std::fabs(a[i] - b[i])));
        s = std::max(s, double(std::fabs(b[i])));
    }
    return a.size() == b.size() ? m / std::max(s, 1e-30) : INFINITY;
}

// Runs benchmarks/sparse_torch.py on the exported maps; fills torch times and max |diff|.
bool run_torch_peer(const std::string& py, const std::vector<std::string>& names,
                    const std::vector<const KernelMap*>& maps, const std::vector<LayerData>& data, int reps,
                    std::vector<LayerResult>* res) {
    const std::string dir = "/tmp/lsf_bench_sparse." + std::to_string(getpid());
    const std::string mkdir = "mkdir -p " + dir;
    if (std::system(mkdir.c_str()) != 0) return false;
    write_exchange(dir + "/layers.bin", names, maps, data);
    const std::string script = std::string(LSF_SOURCE_DIR) + "/benchmarks/sparse_torch.py";
    // docs/performance.md: the tuned configuration (2 threads, OpenBLAS 1 thread, SkylakeX, malloc tunables).
    const std::string env = "OMP_NUM_THREADS=" + std::to_string(omp_get_max_threads()) +
                            " OMP_PROC_BIND=close OMP_PLACES=cores OPENBLAS_NUM_THREADS=1 OPENBLAS_CORETYPE=SkylakeX"
                            " GLIBC_TUNABLES=glibc.malloc.mmap_threshold=4294967296:glibc.malloc.trim_threshold="
                            "4294967296";
    const std::string cmd = env + " " + py + " " + script + " --in " + dir + "/layers.bin --out " + dir +
                            "/results.bin --times " + dir + "/times.txt --reps " + std::to_string(reps) +
                            " > " + dir + "/log.txt 2>&1";
    std::printf("running the PyTorch peer: %s\n", script.c_str());
    std::fflush(stdout);
    const int rc = std::system(cmd.c_str());
    std::vector<std::vector<float>> y, dx, dw;
    std::ifstream tf(dir + "/times.txt");
    bool ok = rc == 0 && tf.good() && read_peer_results(dir + "/results.bin", data, &y, &dx, &dw);
    if (!ok) {
        std::printf("  PyTorch peer unavailable (exit %d; see %s/log.txt)\n", rc, dir.c_str());
        return false;
    }
    for (size_t i = 0; i < res->size(); ++i) {
        tf >> (*res)[i].torch_fwd >> (*res)[i].torch_bwd;
        (*res)[i].max_dy = max_rel_diff(data[i].y, y[i]);
        (*res)[i].max_dx = max_rel_diff(data[i].dx, dx[i]);
        (*res)[i].max_dw = max_rel_diff(data[i].dw, dw[i]);
    }
    const std::string rm = "rm -rf " + dir;
    if (std::system(rm.c_str()) != 0) std::printf("  (could not remove %s)\n", dir.c_str());
    return tf.good() || tf.eof();
}

void print_layers(Report& rep, const std::vector<LayerSpec>& layers, const std::vector<LayerResult>& res,
                  bool torch_ok) {
    std::printf("\n%-10s %-12s %7s %7s %8s %6s %7s %7s %7s %7s %6s %6s %6s %5s", "layer", "key", "n_in", "n_out",
                "pairs", "C", "map ms", "fwd ms", "bwd ms", "GF/s", "GEMM", "%GEMM", "map%", "");
    if (torch_ok) std::printf(" %7s %7s %6s %6s %8s", "t.fwd", "t.bwd", "xfwd", "xbwd", "rel|d|");
    std::printf("\n");
    rep.begin_array("layers");
    for (size_t i = 0; i < res.size(); ++i) {
        const LayerResult& r = res[i];
        const LayerSpec& l = layers[i];
        const double gf = r.flops / r.fwd_min * 1e-9, gemm = r.gemm_min > 0 ? r.flops / r.gemm_min * 1e-9 : 0;
        const double bgf = 2 * r.flops / r.bwd_min * 1e-9;
        char ch[16];
        std::snprintf(ch, sizeof ch, "%d>%d", l.cin, l.cout);
        std::printf("%-10s %-12s %7lld %7lld %8lld %6s %7.3f %7.3f %7.3f %7.1f %6.1f %5.0f%% %5.0f%% %5s", l.name,
                    l.key, (long long)r.n_in, (long long)r.n_out, (long long)r.pairs, ch, 1e3 * r.map_min,
                    1e3 * r.fwd_min, 1e3 * r.bwd_min, gf, gemm, gemm > 0 ? 100 * gf / gemm : 0,
                    r.map_min > 0 ? 100 * r.map_min / r.fwd_min : 0, "");
        double mx = std::max({r.max_dy, r.max_dx, r.max_dw});
        if (torch_ok)
            std::printf(" %7.3f %7.3f %5.1fx %5.1fx %8.1e", 1e3 * r.torch_fwd, 1e3 * r.torch_bwd,
                        r.torch_fwd / r.fwd_med, r.torch_bwd / r.bwd_med, mx);
        std::printf("\n");
        rep.item({{"index", double(i)}, {"n_in", double(r.n_in)}, {"n_out", double(r.n_out)},
                  {"pairs", double(r.pairs)}, {"cin", double(l.cin)}, {"cout", double(l.cout)},
                  {"map_ms", 1e3 * r.map_min}, {"forward_min_ms", 1e3 * r.fwd_min},
                  {"forward_median_ms", 1e3 * r.fwd_med}, {"backward_min_ms", 1e3 * r.bwd_min},
                  {"backward_median_ms", 1e3 * r.bwd_med}, {"useful_gflops_fwd", gf}, {"useful_gflops_bwd", bgf},
                  {"onednn_gemm_gflops", gemm}, {"torch_forward_ms", 1e3 * r.torch_fwd},
                  {"torch_backward_ms", 1e3 * r.torch_bwd}, {"map_bytes", double(r.map_bytes)},
                  {"feature_bytes", double(r.feature_bytes)}, {"max_rel_diff_vs_torch", torch_ok ? mx : -1}});
    }
    rep.end_array();
    double tf = 0, tb = 0, of = 0, ob = 0, ofm = 0, obm = 0;
    for (const LayerResult& r : res) {
        tf += r.torch_fwd;
        tb += r.torch_bwd;
        of += r.fwd_min;
        ob += r.bwd_min;
        ofm += r.fwd_med;
        obm += r.bwd_med;
    }
    std::printf("sum of convs: forward %.2f ms, backward %.2f ms (min; medians %.2f / %.2f)", 1e3 * of, 1e3 * ob,
                1e3 * ofm, 1e3 * obm);
    if (torch_ok)
        std::printf("; PyTorch gather-mm-scatter peer (medians) %.2f / %.2f ms -> %.1fx / %.1fx faster (median vs median)",
                    1e3 * tf, 1e3 * tb, tf / ofm, tb / obm);
    std::printf("\n  GF/s = useful GFLOP/s (2 x pairs x Cin x Cout / forward time); GEMM = oneDNN matmul at the\n"
                "  same per-offset shapes (dense, no gather/scatter); map%% = map build / forward of the layer\n"
                "  that builds it; xfwd / xbwd = PyTorch median / our median.\n");
    rep.kv("convs_forward_ms", 1e3 * of);
    rep.kv("convs_backward_ms", 1e3 * ob);
    if (torch_ok) {
        rep.kv("torch_convs_forward_ms", 1e3 * tf);
        rep.kv("torch_convs_backward_ms", 1e3 * tb);
    }
}

// ---------------- voxel-count sweep ----------------
struct SweepPoint {
    std::string source;
    int64_t voxels = 0, pairs = 0;
    double macs = 0;  // useful MACs of the 12 convs: sum over layers of pairs x Cin x Cout
    Spread t;         // whole-backbone forward (maps + convs + BN/ReLU), seconds
};

// Full 360-degree range at KITTI voxel size, no voxel cap; per source (sweep_sources: every shipped
// profile's simulated frame and the real KITTI scan when present) fewer voxels by point subsampling,
// more by merging the frame rotated about z (sweep_cloud, sweep_step in apps/bench/scaling.h).
std::vector<SweepPoint> voxel_sweep(const std::vector<SweepSource>& sources, int reps, int points) {
    VoxelConfig vc = kitti_voxels();
    vc.grid = make_grid_info({-70.4, -70.4, -3, 70.4, 70.4, 1}, vc.grid.voxel_size, vc.grid.bev_stride);
    vc.max_voxels_test = 1 << 30;
    const Int3 ss = vc.grid.sparse_shape();
    const GridShape shape{1, ss[0], ss[1], ss[2]};
    std::vector<SweepPoint> out;
    Workspace ws = make_workspace(4);
    for (const SweepSource& src : sources) {
        const double n_full = double(voxelize(src.points.data(), int64_t(src.points.size() / 4), 4, vc, false).num_voxels);
        for (double target : sweep_targets(points)) {
            const SweepStep st = sweep_step(target, n_full);
            const std::vector<float> pts = sweep_cloud(src.points, st.merged, st.keep);
            Voxels v = voxelize(pts.data(), int64_t(pts.size() / 4), 4, vc, false);
            std::vector<float> feat;
            std::vector<int32_t> coords;
            batch_voxels({&v}, &feat, &coords);
            std::vector<double> t;
            for (int it = 0; it < reps + 1; ++it) {  // one warm-up
                double s = backbone_forward(feat, coords, shape, 4, ws);
                if (it) t.push_back(s);
            }
            Net net = build_net(coords, shape, 4);
            SweepPoint sp;
            sp.source = src.name;
            sp.voxels = v.num_voxels;
            for (size_t i = 0; i < net.layers.size(); ++i) {
                if (i == 0 || net.maps[i] != net.maps[i - 1]) sp.pairs += net.maps[i]->total_pairs();
                sp.macs += double(net.maps[i]->total_pairs()) * net.layers[i].cin * net.layers[i].cout;
            }
            sp.t = spread_of(t);
            out.push_back(sp);
        }
    }
    return out;
}

// Prints and reports the sweep: per point median and range, % of the FMA peak and time / floor
// (useful MACs at the FMA peak), then the log-log exponent b of time = a * voxels^b, pooled and
// per source. Returns the pooled fit.
PowerFit report_sweep(Report& rep, const std::vector<SweepPoint>& pts, double fma_gflops) {
    std::printf("  %-28s %8s %10s %17s %9s %10s %7s %8s\n", "source", "voxels", "median ms", "range ms",
                "ns/voxel", "GMAC", "%peak", "x floor");
    rep.begin_array("sweep");
    std::vector<std::string> names;
    std::vector<double> vx, vt;
    for (const SweepPoint& s : pts) {
        if (names.empty() || names.back() != s.source) names.push_back(s.source);
        const double floor_s = 2 * s.macs / (fma_gflops * 1e9), pct = 100 * floor_s / s.t.median;
        std::printf("  %-28s %8lld %10.2f %8.2f..%-8.2f %9.1f %10.3f %6.1f%% %8.1f\n", s.source.c_str(),
                    (long long)s.voxels, 1e3 * s.t.median, 1e3 * s.t.min, 1e3 * s.t.max,
                    1e9 * s.t.median / double(s.voxels), s.macs * 1e-9, pct, s.t.median / floor_s);
        rep.item({{"source_index", double(names.size() - 1)}, {"voxels", double(s.voxels)},
                  {"pairs", double(s.pairs)}, {"gmac", s.macs * 1e-9}, {"forward_ms", 1e3 * s.t.median},
                  {"median_ms", 1e3 * s.t.median}, {"min_ms", 1e3 * s.t.min}, {"max_ms", 1e3 * s.t.max},
                  {"reps", double(s.t.n)}, {"pct_fma_peak", pct}, {"floor_ratio", s.t.median / floor_s}});
        vx.push_back(double(s.voxels)), vt.push_back(s.t.median);
    }
    rep.end_array();
    for (size_t i = 0; i < names.size(); ++i) rep.kv("sweep_source/" + std::to_string(i), names[i]);
    const PowerFit f = fit_power_law(vx, vt);
    std::printf("  fit time = a * voxels^b over all %d points: b = %.3f (r2 %.3f; linear is b = 1)\n", f.n, f.b, f.r2);
    rep.kv("sweep_exponent_b", f.b), rep.kv("sweep_coefficient_a", f.a), rep.kv("sweep_fit_r2", f.r2);
    // Thinning a frame also lowers its neighbour density (fewer pairs per voxel), so the work is not
    // proportional to the voxel count either: time against the useful MACs separates the two.
    std::vector<double> vm;
    for (const SweepPoint& s : pts) vm.push_back(s.macs);
    const PowerFit fm = fit_power_law(vm, vt), wm = fit_power_law(vx, vm);
    std::printf("  work: MACs = a * voxels^%.3f; time = a * MACs^b: b = %.3f (r2 %.3f)\n", wm.b, fm.b, fm.r2);
    rep.kv("sweep_macs_exponent", wm.b), rep.kv("sweep_exponent_b_vs_macs", fm.b);
    for (size_t i = 0; i < names.size(); ++i) {
        std::vector<double> x, y;
        for (const SweepPoint& s : pts)
            if (s.source == names[i]) x.push_back(double(s.voxels)), y.push_back(s.t.median);
        const PowerFit g = fit_power_law(x, y);
        if (!g.ok) continue;
        std::printf("    %-28s b = %.3f (r2 %.3f, %lld..%lld voxels)\n", names[i].c_str(), g.b, g.r2,
                    (long long)*std::min_element(x.begin(), x.end()), (long long)*std::max_element(x.begin(), x.end()));
        rep.kv("sweep_exponent_b/" + std::to_string(i), g.b);
    }
    return f;
}


// SubM map: sorted keys (the default) vs the parallel open-addressing hash, per level.
void compare_map_builders(Report& rep, const Net& net, const GridShape& shape0, int reps) {
    std::printf("\nSubM kernel map, sorted keys vs open-addressing hash (min of %d):\n", reps);
    rep.begin_array("subm_map_builders");
    GridShape s = shape0;
    size_t level = 0;
    for (const LayerSpec& l : net.layers) {
        if (!l.subm) {
            s = conv_output_shape(s, l.geom);
            ++level;
            continue;
        }
        if (&l != &net.layers[0] && (&l - 1)->subm) continue;  // one per level
        const std::vector<int32_t>& c = net.level_coords[level];
        const int64_t n = int64_t(c.size() / 4);
        std::vector<double> ts, th;
        for (int it = 0; it < reps + 1; ++it) {
            double t0 = now_s();
            KernelMap a = kernel_map_subm(c.data(), n, s, {3, 3, 3});
            double t1 = now_s();
            KernelMap b = kernel_map_subm_hash(c.data(), n, s, {3, 3, 3});
            double t2 = now_s();
            if (it) {
                ts.push_back(t1 - t0);
                th.push_back(t2 - t1);
            }
        }
        const double probes = double(n) * 13;
        std::printf("  %-8s n=%6lld  sorted %6.3f ms (%4.1f ns/probe)   hash %6.3f ms (%4.1f ns/probe)\n", l.key,
                    (long long)n, 1e3 * min_of(ts), 1e9 * min_of(ts) / probes, 1e3 * min_of(th),
                    1e9 * min_of(th) / probes);
        rep.item({{"voxels", double(n)}, {"sorted_ms", 1e3 * min_of(ts)}, {"hash_ms", 1e3 * min_of(th)}});
    }
    rep.end_array();
}

// The sweep section (part of the default run; `--sweep` runs it alone): sources, timing, report.
void run_sweep(const lsf::app::Args& a, Report& rep, double fma0, int reps, bool quick) {
    const std::vector<std::string> real = velodyne_files(a.str("--data", default_data_dir()));
    const std::string real_dir = real.empty() ? a.str("--data", default_data_dir()) + " (no */training/velodyne)"
                                              : real.front().substr(0, real.front().rfind('/'));
    const std::vector<SweepSource> sources =
        sweep_sources(real_dir, int(a.integer("--sweep-profiles", 1 << 30, 0, 1 << 30)));
    const int points = int(a.integer("--sweep-points", 0, 0, 1000));
    const int sreps = quick ? std::max(1, reps) : std::max(3, reps / 2);
    std::printf("\nvoxel-count sweep (VoxelBackBone8x forward: maps + convs + BN/ReLU; full 360-degree range at\n"
                "KITTI voxel size, no voxel cap; %zu sources, frames thinned or rotated copies merged; median and\n"
                "range of %d repetitions; %%peak and x floor: useful MACs at the FMA peak):\n",
                sources.size(), sreps);
    const std::vector<SweepPoint> pts = voxel_sweep(sources, sreps, points);
    // Under load one calibration can read low (a floor too slow, > 100 % of "peak"): the higher of
    // the calibrations before and after the sweep is the peak the floor is taken at.
    const double peak = std::max(fma0, fma_peak_gflops(quick ? 0.3 : 1.0));
    std::printf("  (floor at %.1f GFLOP/s: the higher of the FMA calibrations before and after the sweep)\n", peak);
    report_sweep(rep, pts, peak);
    rep.kv("sweep_fma_peak_gflops", peak);
    rep.kv("sweep_reps", sreps);
}

// First line of a shell command's output ("" on failure): git SHA and CPU model for the report.
std::string shell_line(const std::string& cmd) {
    std::string out;
    if (FILE* p = popen(cmd.c_str(), "r")) {
        char buf[256];
        if (std::fgets(buf, sizeof buf, p)) out = buf;
        pclose(p);
    }
    while (!out.empty() && (out.back() == '\n' || out.back() == '"')) out.pop_back();
    return out;
}

int run_bench_sparse(int argc, char** argv) {
    lsf::app::Args a(argc, argv, {"--json", "--threads", "--reps", "--data", "--frames", "--python", "--mode", "--sweep-points",
                      "--sweep-profiles"},
                     {"--no-torch", "--no-sweep", "--quick", "--sweep"});
    lsf::app::set_threads(a);
    const bool quick = a.has("--quick");
    const int reps = int(a.integer("--reps", quick ? 3 : 10, 1, 1000000));
    const int threads = omp_get_max_threads();
    Report rep;
    rep.begin();
    rep.kv("threads", threads);
    rep.kv("git_sha", shell_line("git -C " + std::string(LSF_SOURCE_DIR) + " rev-parse --short HEAD 2>/dev/null"));
    rep.kv("cpu", shell_line("lscpu | sed -n 's/^Model name: *//p'"));
    for (const char* e : {"OMP_NUM_THREADS", "OMP_PROC_BIND", "OMP_PLACES", "LSF_NUM_THREADS"})
        rep.kv(std::string("env_") + e, std::getenv(e) ? std::getenv(e) : "");
    rep.kv("avx512_kernels", sconv_has_avx512() ? 1 : 0);
    fma_peak_gflops(0.5);  // warm-up: idle vCPUs of a VM take a moment to come up to speed
    const double fma0 = fma_peak_gflops(quick ? 0.3 : 1.0);
    rep.kv("fma_peak_start_gflops", fma0);
    std::printf("lsf bench sparse: %d threads, FMA calibration %.1f GFLOP/s\n", threads, fma0);
    if (a.has("--sweep")) {  // the voxel-count sweep alone
        run_sweep(a, rep, fma0, reps, quick);
        const double fma1 = fma_peak_gflops(quick ? 0.3 : 1.0);
        rep.kv("fma_peak_end_gflops", fma1);
        std::printf("FMA calibration end %.1f GFLOP/s (start %.1f; %s)\n", fma1, fma0,
                    std::fabs(fma1 - fma0) > 0.1 * fma0 ? "DIFFERS > 10 %: discard this run" : "stable");
        if (a.has("--json")) rep.write(a.str("--json"));
        return 0;
    }

    // ---- input: a real KITTI frame (or a synthetic scene), KITTI voxelisation ----
    Frame frame = load_frame(a.str("--data", default_data_dir()), int(a.integer("--frames", 0, 0, 1000000)));
    const VoxelConfig vc = kitti_voxels();
    const bool training = a.str("--mode", "test") == "train";
    std::vector<double> tv;
    Voxels vox;
    for (int it = 0; it < reps; ++it) {
        double t0 = now_s();
        vox = voxelize(frame.points.data(), frame.n, 4, vc, training);
        tv.push_back(now_s() - t0);
    }
    std::vector<float> feat0;
    std::vector<int32_t> coords;
    batch_voxels({&vox}, &feat0, &coords);
    const Int3 ss = vc.grid.sparse_shape();  // grid[::-1] + [1, 0, 0]
    const GridShape shape{1, ss[0], ss[1], ss[2]};
    std::printf("input: %s, %lld points -> %lld voxels (%s cap), voxelise+MeanVFE %.2f ms\n", frame.source.c_str(),
                (long long)frame.n, (long long)vox.num_voxels, training ? "train" : "test", 1e3 * min_of(tv));
    rep.kv("input", frame.source);
    rep.kv("points", double(frame.n));
    rep.kv("voxels", double(vox.num_voxels));
    rep.kv("voxelize_ms", 1e3 * min_of(tv));

    // ---- per layer ----
    Net net = build_net(coords, shape, 4);
    std::vector<LayerData> data;
    std::vector<LayerResult> res = time_layers(net, reps, &data);
    time_maps(coords, shape, 4, reps, &res);
    const std::string py = a.str("--python", "/usr/bin/python3");
    bool torch_ok = false;
    if (!a.has("--no-torch")) torch_ok = run_torch_peer(py, net_layer_names(net.layers), net.maps, data, reps, &res);
    print_layers(rep, net.layers, res, torch_ok);
    compare_map_builders(rep, net, shape, reps);

    // ---- whole backbone forward (maps + convs + BN/ReLU, eval) ----
    std::vector<double> tb;
    Workspace ws = make_workspace(4);
    for (int it = 0; it < reps + 2; ++it) {
        double t = backbone_forward(feat0, coords, shape, 4, ws);
        if (it >= 2) tb.push_back(t);
    }
    const double bev_conv_gflops = onednn_conv_gflops(reps);  // 3x3 128->128 @ 200x176, the BEV workhorse
    const double bev_ms = 1e3 * 2 * 69.64 / bev_conv_gflops;  // BaseBEVBackbone+head 69.64 GMAC (docs/performance.md)
    std::printf("\nVoxelBackBone8x forward (maps + convs + BN/ReLU): min %.2f ms, median %.2f ms\n", 1e3 * min_of(tb),
                1e3 * median_of(tb));
    std::printf("dense BEV backbone + head at the same-run oneDNN conv rate %.0f GFLOP/s: %.0f ms -> 3D/2D = %.1f %%"
                " (target <= 10 %%)\n", bev_conv_gflops, bev_ms, 100.0 * 1e3 * min_of(tb) / bev_ms);
    rep.kv("backbone_forward_min_ms", 1e3 * min_of(tb));
    rep.kv("backbone_forward_median_ms", 1e3 * median_of(tb));
    rep.kv("onednn_conv3x3_gflops", bev_conv_gflops);
    rep.kv("bev_projected_ms", bev_ms);

    // ---- voxel-count sweep (360-degree range, frames merged for the large end) ----
    if (!a.has("--no-sweep")) run_sweep(a, rep, fma0, reps, quick);
    const double fma1 = fma_peak_gflops(quick ? 0.3 : 1.0);
    rep.kv("fma_peak_end_gflops", fma1);
    rep.kv("peak_rss_mb", peak_rss_mb());
    std::printf("\nFMA calibration end %.1f GFLOP/s (start %.1f; %s), peak RSS %.0f MB\n", fma1, fma0,
                std::fabs(fma1 - fma0) > 0.1 * fma0 ? "DIFFERS > 10 %: discard this run" : "stable", peak_rss_mb());
    if (a.has("--json")) rep.write(a.str("--json"));
    return 0;
}

}  // namespace

LSF_COMMAND("bench sparse", "sparse-convolution benchmark (VoxelBackBone8x layers on real KITTI frames)",
            run_bench_sparse);
