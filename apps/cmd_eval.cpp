// `lsf eval`: the official KITTI object evaluation of a result folder against a label folder
// (lib/eval/kitti_eval.h), printing OpenPCDet's table, optional JSON (AP in percent), AP by
// distance bins, ST3D's Closed Gap of three JSON reports, and a jittered-labels helper that
// writes simulated results for trying the evaluation on real labels. Docs: docs/eval.md.
#include <cstdint>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "apps/cli.h"
#include "lib/core/check.h"
#include "lib/eval/eval_report.h"
#include "lib/eval/kitti_eval.h"
#include "lib/eval/synthetic.h"
#include "lib/io/io_util.h"
#include "lib/io/kitti.h"

namespace fs = std::filesystem;
using namespace lsf;
using namespace lsf::eval;

static const char* kUsage =
    "usage: lsf eval --labels LABEL_DIR --results RESULT_DIR [--frames FILE]\n"
    "                [--classes Car,Pedestrian,Cyclist] [--metric r40|r11] [--json OUT]\n"
    "                [--range-bins 0,30,50,80] [--eval-mode kitti|overall] [--threads T]\n"
    "       lsf eval --closed-gap SOURCE.json ORACLE.json MODEL.json\n"
    "       lsf eval --write-jittered OUT_DIR --labels LABEL_DIR [--frames FILE] [--seed S] [--noise K]\n"
    "  KITTI devkit rules (bbox / bev / 3d / aos; Easy / Moderate / Hard); prints OpenPCDet's table.\n"
    "  --json writes the first overlap set's AP (percent) for --metric; --range-bins adds AP per\n"
    "  distance bin [a, b) of hypot(x, z) of the camera-frame box location. --eval-mode overall:\n"
    "  ST3D's 360-degree protocol (dummy 2-D boxes [0, 0, 50, 50], truncation and occlusion 0 on\n"
    "  labels and results; one value, printed in every difficulty column).\n";

static std::vector<std::string> split_commas(const std::string& s) {
    std::vector<std::string> out;
    std::stringstream ss(s);
    std::string tok;
    while (std::getline(ss, tok, ','))
        if (!tok.empty()) out.push_back(tok);
    return out;
}

static ApTable read_ap_json(const std::string& path) {
    LSF_CHECK(file_exists(path), "eval: JSON report '%s' not found", path.c_str());
    YAML::Node root;
    try {
        root = YAML::LoadFile(path);
    } catch (const YAML::Exception& e) {
        LSF_FAIL("eval: cannot parse '%s': %s", path.c_str(), e.what());
    }
    LSF_CHECK(root.IsMap(), "eval: '%s' is not an lsf eval JSON report (top level not an object)",
              path.c_str());
    ApTable t;
    for (const auto& cls : root) {
        const std::string key = cls.first.as<std::string>();
        if (!cls.second.IsMap() || key == "protocol" || key == "reported") continue;  // lsf test's extras
        for (const auto& metric : cls.second) {
            const std::string m = metric.first.as<std::string>();
            if (m == "by_range" || !metric.second.IsMap()) continue;
            for (const auto& d : metric.second) {
                try {
                    t[cls.first.as<std::string>()][m][d.first.as<std::string>()] = d.second.as<double>();
                } catch (const YAML::Exception&) {
                    LSF_FAIL("eval: '%s': %s/%s is not a number", path.c_str(),
                             cls.first.as<std::string>().c_str(), m.c_str());
                }
            }
        }
    }
    return t;
}

static int write_jittered(const app::Args& a) {
    const std::string labels = a.str("--labels"), out = a.str("--write-jittered");
    const uint64_t seed = static_cast<uint64_t>(a.integer("--seed", 0, 0, INT64_MAX));
    std::vector<std::string> frames;
    if (a.has("--frames")) {
        frames = read_image_set(a.str("--frames"));
    } else {
        for (const auto& e : fs::directory_iterator(labels))
            if (e.path().extension() == ".txt") frames.push_back(e.path().stem().string());
        std::sort(frames.begin(), frames.end());
    }
    fs::create_directories(out);
    JitterParams p;
    const double k = a.number("--noise", 1.0, 0, 1e6);  // scales every noise term and the miss / FP rates
    p.miss_rate = std::min(1.0, p.miss_rate * k);
    p.fp_per_frame *= k;
    p.sigma_xz *= k;
    p.sigma_y *= k;
    p.sigma_size *= k;
    p.sigma_yaw *= k;
    p.flip_rate = std::min(1.0, p.flip_rate * k);
    p.sigma_px *= k;
    size_t n = 0;
    for (size_t i = 0; i < frames.size(); ++i) {
        const auto gt = read_kitti_label(labels + "/" + frames[i] + ".txt");
        const auto det = jitter_detections(gt, p, seed, std::stoull(frames[i]));
        write_kitti_result(out + "/" + frames[i] + ".txt", det, 4);
        n += det.size();
    }
    std::printf("wrote %zu jittered result files (%zu detections, seed %llu, noise x%g) to %s\n",
                frames.size(), n, static_cast<unsigned long long>(seed), k, out.c_str());
    return 0;
}

static void print_ranges(const std::vector<RangeResult>& ranges, bool r40) {
    std::printf("\n%s by distance (first overlap set, Moderate):\n", r40 ? "AP_R40" : "AP_R11");
    std::printf("%-9s %-15s %8s %8s %8s\n", "range_m", "class", "bbox", "bev", "3d");
    for (const RangeResult& rr : ranges) {
        const ApTable t = ap_table(rr.result, r40);
        for (const auto& [cls, ms] : t) {
            auto get = [&](const char* m) {
                auto it = ms.find(m);
                return it == ms.end() ? std::string("-") : strprintf("%.4f", it->second.at("moderate"));
            };
            std::printf("%-9s %-15s %8s %8s %8s\n", rr.label.c_str(), cls.c_str(), get("bbox").c_str(),
                        get("bev").c_str(), get("3d").c_str());
        }
    }
}

static int run_eval(int argc, char** argv) {
    app::Args a(argc, argv,
                {"--labels", "--results", "--frames", "--classes", "--metric", "--json",
                 "--range-bins", "--threads", "--write-jittered", "--seed", "--noise", "--eval-mode"},
                {"--help", "--closed-gap"});
    if (a.has("--help")) {
        std::printf("%s", kUsage);
        return 0;
    }
    if (a.has("--closed-gap")) {
        LSF_CHECK(a.positional().size() == 3,
                  "eval --closed-gap needs SOURCE.json ORACLE.json MODEL.json (got %zu files)",
                  a.positional().size());
        const auto& p = a.positional();
        std::printf("Closed Gap = (AP_model - AP_source) / (AP_oracle - AP_source) x 100 %%\n%s",
                    closed_gap_report(read_ap_json(p[0]), read_ap_json(p[1]), read_ap_json(p[2])).c_str());
        return 0;
    }
    LSF_CHECK(a.positional().empty(), "eval: unexpected argument '%s'", a.positional()[0].c_str());
    app::set_threads(a);
    if (a.has("--write-jittered")) return write_jittered(a);

    const std::string metric = a.str("--metric", "r40");
    LSF_CHECK(metric == "r40" || metric == "r11", "eval: --metric must be r40 or r11, got '%s'",
              metric.c_str());
    const bool r40 = metric == "r40";
    EvalOptions opt;
    if (a.has("--classes")) opt.classes = split_commas(a.str("--classes"));
    LSF_CHECK(!opt.classes.empty(), "eval: --classes is empty");

    const auto t0 = std::chrono::steady_clock::now();
    const std::string mode = a.str("--eval-mode", "kitti");
    LSF_CHECK(mode == "kitti" || mode == "overall", "eval: --eval-mode must be kitti or overall, got '%s'",
              mode.c_str());
    EvalSet set = load_eval_set(a.str("--labels"), a.str("--results"), a.str("--frames", ""));
    if (mode == "overall")
        for (size_t i = 0; i < set.frames.size(); ++i) {
            set.gt[i] = to_overall_objects(set.gt[i], opt.classes);
            set.det[i] = to_overall_objects(set.det[i], opt.classes);
        }
    const auto t1 = std::chrono::steady_clock::now();
    const EvalResult res = evaluate_kitti(set.gt, set.det, opt);
    std::vector<RangeResult> ranges;
    if (a.has("--range-bins")) {
        std::vector<double> edges;
        for (const std::string& s : split_commas(a.str("--range-bins"))) {
            double v;
            LSF_CHECK(parse_double(s, &v) && v >= 0, "eval: bad --range-bins value '%s'", s.c_str());
            LSF_CHECK(edges.empty() || v > edges.back(), "eval: --range-bins must increase");
            edges.push_back(v);
        }
        LSF_CHECK(edges.size() >= 2, "eval: --range-bins needs at least two edges, e.g. 0,30,50,80");
        for (size_t k = 0; k + 1 < edges.size(); ++k) {
            EvalOptions o = opt;
            o.range_min = edges[k];
            o.range_max = edges[k + 1];
            ranges.push_back({strprintf("%g-%g", edges[k], edges[k + 1]),
                              evaluate_kitti(set.gt, set.det, o)});
        }
    }
    const auto t2 = std::chrono::steady_clock::now();

    std::printf("%s", format_openpcdet_table(res).c_str());
    for (const ClassResult& c : res.classes)
        if (!c.evaluated)
            std::printf("%s: no detections, not evaluated (KITTI devkit rule)\n", c.name.c_str());
    if (!ranges.empty()) print_ranges(ranges, r40);
    std::printf("%s", reported_summary(res, r40, mode).c_str());
    if (a.has("--json")) {
        const std::string path = a.str("--json");
        EvalProtocol protocol;
        protocol.eval_mode = mode;
        write_file_atomic(path, eval_json(res, r40, ranges, &protocol));
        std::printf("wrote %s (%s, first overlap set, percent)\n", path.c_str(), metric.c_str());
    }
    using sec = std::chrono::duration<double>;
    std::fprintf(stderr, "eval: %zu frames, read %.2f s, evaluated %.2f s\n", set.frames.size(),
                 sec(t1 - t0).count(), sec(t2 - t1).count());
    return 0;
}

LSF_COMMAND("eval", "KITTI object evaluation (bbox/bev/3d/aos, AP_R40/R11), closed gap", run_eval);
