#include "apps/bench/detector_scaling.h"

#include <omp.h>

#include <algorithm>
#include <cstdio>

#include "apps/bench/fma_peak.h"
#include "apps/bench/scaling.h"
#include "apps/bench/sweep_sources.h"
#include "lib/autograd/autograd.h"
#include "lib/core/clock.h"
#include "lib/core/rng.h"
#include "detectors/backbones_3d/pfe/voxel_set_abstraction.h"
#include "detectors/pv_rcnn.h"
#include "detectors/stage_observer.h"

namespace lsf::bench {

void detector_sweep(det::Detector3D& model, const det::DetectionDataset& test_set, double dense_macs,
                    const std::string& real_dir, int reps, int points, int profiles, double fma_gflops, Report* rep) {
    const std::vector<SweepSource> sources = sweep_sources(real_dir, profiles > 0 ? profiles : 1 << 30);
    model.module().eval();
    const augment::AugFrame base = test_set.load_frame(0);
    // The floor is computed after the sweep, at the higher of the calibrations before and after it.
    std::printf("\ndetector forward against voxel count (eval, batch 1, the config's range and voxeliser, voxel cap\n"
                "raised; %zu sources; median and range of %d repetitions; floor = the dense 2-D %.2f GMAC at the\n"
                "FMA peak, a lower bound: the 3-D and ROI-head MACs are not counted)\n",
                sources.size(), reps, dense_macs * 1e-9);
    struct Row {
        size_t source;
        int64_t voxels;
        Spread t;
    };
    std::vector<Row> rows;
    std::vector<double> vx, vt;
    std::vector<std::string> names;
    std::vector<std::pair<int64_t, double>> per;  // (voxels, median s) in order, for per-source fits
    std::vector<size_t> owner;
    for (size_t si = 0; si < sources.size(); ++si) {
        names.push_back(sources[si].name);
        auto frame_of = [&](const SweepStep& st) {  // the cloud through the config's DATA_PROCESSOR
            augment::AugFrame af = base;
            af.points.dim = 4;
            af.points.ring.clear();
            af.points.data = sweep_cloud(sources[si].points, st.merged, st.keep);
            af.boxes.clear(), af.names.clear();
            Rng rng(1);
            return test_set.finish_frame(std::move(af), rng, sources[si].name);
        };
        const double n_full = double(frame_of({1, 1.0}).voxels.num_voxels);
        for (double target : sweep_targets(points)) {
            det::Batch b;
            b.frames.push_back(frame_of(sweep_step(target, n_full)));
            const int64_t nv = b.frames[0].voxels.num_voxels;
            if (nv <= 0) continue;
            std::vector<double> t;
            for (int r = 0; r < reps + 1; ++r) {
                const double t0 = now_s();
                model.predict(b);
                if (r) t.push_back(now_s() - t0);
            }
            rows.push_back({si, nv, spread_of(t)});
        }
    }
    const double peak = std::max(fma_gflops, fma_peak_gflops(0.5)), floor_s = 2 * dense_macs / (peak * 1e9);
    std::printf("  floor: %.1f ms (FMA peak %.1f GFLOP/s, the higher calibration before / after the sweep)\n",
                1e3 * floor_s, peak);
    std::printf("  %-28s %8s %10s %17s %7s %8s\n", "source", "voxels", "median ms", "range ms", "%peak", "x floor");
    rep->begin_array("detector_sweep");
    for (const Row& w : rows) {
        const Spread& s = w.t;
        const double pct = 100 * floor_s / s.median;
        std::printf("  %-28s %8lld %10.1f %8.1f..%-8.1f %6.1f%% %8.2f\n", sources[w.source].name.c_str(),
                    (long long)w.voxels, 1e3 * s.median, 1e3 * s.min, 1e3 * s.max, pct, s.median / floor_s);
        rep->item({{"source_index", double(w.source)}, {"voxels", double(w.voxels)}, {"median_ms", 1e3 * s.median},
                   {"min_ms", 1e3 * s.min}, {"max_ms", 1e3 * s.max}, {"reps", double(s.n)},
                   {"pct_fma_peak", pct}, {"floor_ratio", s.median / floor_s}});
        vx.push_back(double(w.voxels)), vt.push_back(s.median);
        owner.push_back(w.source);
    }
    rep->end_array();
    for (size_t i = 0; i < names.size(); ++i) rep->kv("detector_sweep_source/" + std::to_string(i), names[i]);
    const PowerFit f = fit_power_law(vx, vt);
    std::printf("  fit time = a * voxels^b over all %d points: b = %.3f (r2 %.3f); the dense BEV part does not\n"
                "  depend on the voxel count, so b < 1 here; the 3-D part alone: `lsf bench sparse --sweep`\n",
                f.n, f.b, f.r2);
    rep->kv("detector_sweep_exponent_b", f.b), rep->kv("detector_sweep_coefficient_a", f.a);
    rep->kv("detector_sweep_fit_r2", f.r2);
    rep->kv("detector_sweep_floor_ms", 1e3 * floor_s), rep->kv("detector_sweep_fma_peak_gflops", peak);
    for (size_t i = 0; i < names.size(); ++i) {
        std::vector<double> x, y;
        for (size_t k = 0; k < vx.size(); ++k)
            if (owner[k] == i) x.push_back(vx[k]), y.push_back(vt[k]);
        const PowerFit g = fit_power_law(x, y);
        if (!g.ok) continue;
        std::printf("    %-28s b = %.3f (r2 %.3f)\n", names[i].c_str(), g.b, g.r2);
        rep->kv("detector_sweep_exponent_b/" + std::to_string(i), g.b);
    }
}

void threads_scaling(det::Detector3D& model, const det::Batch& batch, const det::Batch& train_batch, int reps,
                     int threads, bool backward, Report* rep) {
    const int saved = omp_get_max_threads();
    const int n[2] = {1, std::max(2, threads)};
    std::vector<double> fwd[2], step[2];
    // Warm-up at both thread counts, then A B A B: the two settings see the same machine load.
    for (int r = 0; r < reps + 1; ++r) {
        for (int k = 0; k < 2; ++k) {
            omp_set_num_threads(n[k]);
            model.module().eval();
            double t0 = now_s();
            model.predict(batch);
            if (r) fwd[k].push_back(now_s() - t0);
            if (!backward) continue;
            model.module().train();
            model.module().zero_grad();
            t0 = now_s();
            det::LossTerms l = model.training_loss(train_batch);
            lsf::backward(l.total);
            if (r) step[k].push_back(now_s() - t0);
        }
    }
    omp_set_num_threads(saved);
    model.module().eval();
    std::printf("\nthread scaling (interleaved, %d repetitions each; speed-up = median of the per-repetition ratios "
                "t(1) / t(%d))\n", reps, n[1]);
    auto row = [&](const char* what, const std::vector<double>* t, const std::string& key) {
        std::vector<double> ratio;
        for (size_t i = 0; i < t[0].size() && i < t[1].size(); ++i) ratio.push_back(t[0][i] / t[1][i]);
        const Spread a = spread_of(t[0]), b = spread_of(t[1]), q = spread_of(ratio);
        std::printf("  %-20s 1 thread %8.1f ms (%.1f..%.1f)  %d threads %8.1f ms (%.1f..%.1f)  speed-up %.2f "
                    "(%.2f..%.2f), efficiency %.0f %%\n", what, 1e3 * a.median, 1e3 * a.min, 1e3 * a.max, n[1],
                    1e3 * b.median, 1e3 * b.min, 1e3 * b.max, q.median, q.min, q.max, 100 * q.median / n[1]);
        rep->kv(key + "_1thread_median_ms", 1e3 * a.median);
        rep->kv(key + "_nthreads_median_ms", 1e3 * b.median);
        rep->kv(key + "_speedup_median", q.median);
        rep->kv(key + "_speedup_min", q.min);
        rep->kv(key + "_speedup_max", q.max);
        rep->kv(key + "_efficiency", q.median / n[1]);
    };
    rep->kv("scaling_threads", double(n[1]));
    row("forward (eval)", fwd, "scaling_forward");
    if (backward) row("training step", step, "scaling_train");
}

AbResult ab_dense_peer(det::Detector3D& model, const det::Batch& batch, int rounds, int reps,
                       const std::function<std::vector<double>()>& peer) {
    model.module().eval();
    std::vector<double> ours, theirs, ratio;
    for (int round = 0; round < rounds; ++round) {
        std::vector<double> t;
        for (int r = 0; r < reps + 1; ++r) {
            det::StageTimer st;
            model.predict(batch, &st);
            double s = 0;
            for (const auto& kv : st.stages())
                if (kv.first == "backbone_2d" || kv.first == "dense_head") s += kv.second;
            if (r) t.push_back(1e3 * s);
        }
        const std::vector<double> p = peer();
        if (p.empty()) break;
        ours.push_back(spread_of(t).median), theirs.push_back(p[0]), ratio.push_back(p[0] / ours.back());
    }
    AbResult r;
    r.ours = spread_of(ours), r.peer = spread_of(theirs), r.ratio = spread_of(ratio);
    r.rounds = int(ratio.size());
    return r;
}

namespace {

// One eval forward of `model`, its stage times appended to side->stages (made on first use); then,
// for PV-RCNN, its FPS call alone on the same points. Returns the forward's total seconds.
double timed_side(det::Detector3D& model, const det::Batch& batch, const det::StackedPoints& pts, bool keep,
                  AbSide* side) {
    det::StageTimer t;
    model.predict(batch, &t);
    const double total = t.total();
    auto* pv = dynamic_cast<det::PVRCNN*>(&model.module());
    double fps = 0;
    if (pv) {
        const double t0 = now_s();
        const Tensor idx = pv->pfe().sample_keypoints(pts.xyz, pts.cnt);
        fps = now_s() - t0;
        side->keypoints = idx.numel();
        side->fps_points = pts.xyz.size(0);
    }
    if (!keep) return total;
    auto add = [&](const std::string& name, double s) {
        for (auto& st : side->stages)
            if (st.first == name) return st.second.push_back(s);
        side->stages.push_back({name, {s}});
    };
    for (const auto& st : t.stages()) add(st.first, st.second);
    add("total", total);
    if (pv) side->fps.push_back(fps), side->fps_share.push_back(fps / total);
    return total;
}

}  // namespace

AbDetectors ab_detectors(det::Detector3D& a, const det::Batch& batch_a, det::Detector3D& b, const det::Batch& batch_b,
                         int reps) {
    a.module().eval();
    b.module().eval();
    const det::StackedPoints pa = det::stack_points(batch_a), pb = det::stack_points(batch_b);
    AbDetectors r;
    std::vector<double> ratio;
    for (int rep = 0; rep < reps + 1; ++rep) {  // repetition 0: the warm-up of each
        const double ta = timed_side(a, batch_a, pa, rep > 0, &r.a);
        const double tb = timed_side(b, batch_b, pb, rep > 0, &r.b);
        if (rep > 0) ratio.push_back(ta / tb);
    }
    // "total" last in both lists (a stage seen first in a later repetition cannot occur: same model)
    for (AbSide* s : {&r.a, &r.b})
        std::stable_partition(s->stages.begin(), s->stages.end(), [](const auto& st) { return st.first != "total"; });
    r.ratio = spread_of(ratio);
    return r;
}

}  // namespace lsf::bench
