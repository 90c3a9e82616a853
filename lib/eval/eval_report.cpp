// Loading label / result folders, the JSON report and the Closed Gap table (see eval_report.h).
#include "lib/eval/eval_report.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>

#include "lib/core/check.h"
#include "lib/io/io_util.h"
#include "lib/io/kitti.h"

namespace fs = std::filesystem;

namespace lsf::eval {

std::vector<KittiObject> parse_eval_objects(const std::string& text, bool result,
                                            const std::string& name) {
    std::vector<KittiObject> out;
    const std::vector<std::string> lines = split_lines(text);
    for (size_t li = 0; li < lines.size(); ++li) {
        const int line_no = int(li) + 1;
        const std::vector<std::string> t = split_blanks(lines[li]);
        if (t.empty()) continue;
        LSF_CHECK(t.size() == 16 || (!result && t.size() == 15), "%s:%d: %zu fields, expected %s",
                  name.c_str(), line_no, t.size(), result ? "16 (type, 14 numbers, score)" : "15 or 16");
        double v[15] = {};
        for (size_t i = 1; i < t.size(); ++i)
            LSF_CHECK(parse_double(t[i], &v[i - 1]) && std::isfinite(v[i - 1]),
                      "%s:%d: field %zu is not a finite number: '%s'", name.c_str(), line_no, i + 1,
                      t[i].c_str());
        LSF_CHECK(result || v[1] == std::floor(v[1]), "%s:%d: occlusion must be an integer, got '%s'",
                  name.c_str(), line_no, t[2].c_str());
        KittiObject o;
        o.type = t[0];
        o.truncated = v[0];
        o.occluded = static_cast<int>(v[1]);
        o.alpha = v[2];
        o.bbox = {v[3], v[4], v[5], v[6]};
        o.box = {v[7], v[8], v[9], v[10], v[11], v[12], v[13]};
        o.has_score = t.size() == 16;
        o.score = o.has_score ? v[14] : 0.0;
        out.push_back(o);
    }
    return out;
}

EvalSet load_eval_set(const std::string& label_dir, const std::string& result_dir,
                      const std::string& frames_file) {
    LSF_CHECK(fs::is_directory(label_dir), "eval: label folder '%s' not found", label_dir.c_str());
    LSF_CHECK(fs::is_directory(result_dir), "eval: result folder '%s' not found", result_dir.c_str());
    EvalSet s;
    if (!frames_file.empty()) {
        s.frames = read_image_set(frames_file);
    } else {
        for (const auto& e : fs::directory_iterator(label_dir))
            if (e.is_regular_file() && e.path().extension() == ".txt")
                s.frames.push_back(e.path().stem().string());
        std::sort(s.frames.begin(), s.frames.end());
    }
    LSF_CHECK(!s.frames.empty(), "eval: no frames (no label files in '%s' or an empty --frames list)",
              label_dir.c_str());
    s.gt.resize(s.frames.size());
    s.det.resize(s.frames.size());
    for (size_t i = 0; i < s.frames.size(); ++i) {
        const std::string lp = label_dir + "/" + s.frames[i] + ".txt";
        const std::string rp = result_dir + "/" + s.frames[i] + ".txt";
        LSF_CHECK(file_exists(lp), "eval: label file missing: %s", lp.c_str());
        LSF_CHECK(file_exists(rp), "eval: result file missing: %s (write an empty file for a frame "
                  "without detections)", rp.c_str());
        s.gt[i] = parse_eval_objects(read_file_text(lp), false, lp);
        s.det[i] = parse_eval_objects(read_file_text(rp), true, rp);
    }
    return s;
}

ApTable ap_table(const EvalResult& r, bool r40) {
    static const char* kDiff[3] = {"easy", "moderate", "hard"};
    static const char* kMetric[3] = {"bbox", "bev", "3d"};
    ApTable t;
    for (const ClassResult& c : r.classes) {
        if (!c.evaluated) continue;
        auto& cls = t[c.name];
        for (int m = 0; m < 3; ++m) {
            if ((m == kBbox && !c.eval_image) || (m == kBev && !c.eval_bev) ||
                (m == k3d && !c.eval_3d))
                continue;
            for (int d = 0; d < 3; ++d)
                cls[kMetric[m]][kDiff[d]] =
                    r40 ? ap_r40(c.precision[0][m][d]) : ap_r11(c.precision[0][m][d]);
        }
        if (r.compute_aos && c.eval_image)
            for (int d = 0; d < 3; ++d)
                cls["aos"][kDiff[d]] = r40 ? ap_r40(c.aos[0][d]) : ap_r11(c.aos[0][d]);
    }
    return t;
}

namespace {

void append_metrics(std::string* out, const std::map<std::string, std::map<std::string, double>>& ms,
                    const char* indent) {
    static const char* kOrder[4] = {"bbox", "bev", "3d", "aos"};
    bool first = true;
    for (const char* m : kOrder) {
        auto it = ms.find(m);
        if (it == ms.end()) continue;
        *out += strprintf("%s\n%s\"%s\": {\"easy\": %.4f, \"moderate\": %.4f, \"hard\": %.4f}",
                          first ? "" : ",", indent, m, it->second.at("easy"),
                          it->second.at("moderate"), it->second.at("hard"));
        first = false;
    }
}

}  // namespace

std::vector<KittiObject> to_overall_objects(const std::vector<KittiObject>& objs,
                                            const std::vector<std::string>& classes) {
    auto same = [](const std::string& a, const std::string& b) {
        return a.size() == b.size() &&
               std::equal(a.begin(), a.end(), b.begin(), [](unsigned char x, unsigned char y) {
                   return std::tolower(x) == std::tolower(y);
               });
    };
    std::vector<KittiObject> out;
    for (KittiObject o : objs) {
        if (same(o.type, "DontCare")) continue;
        std::string name = "Person_sitting";
        for (const std::string& c : classes)
            if (same(o.type, c)) name = c;
        if (same(o.type, "Vehicle")) name = "Car";
        o.type = name;
        o.bbox = {0, 0, 50, 50};
        o.truncated = 0;
        o.occluded = 0;
        out.push_back(o);
    }
    return out;
}

namespace {
const char* reported_difficulty() { return "moderate"; }  // both modes: overall fills every column alike
}  // namespace

std::string reported_summary(const EvalResult& r, bool r40, const std::string& eval_mode) {
    const ApTable t = ap_table(r, r40);
    std::string out;
    for (const ClassResult& c : r.classes) {
        auto it = t.find(c.name);
        if (it == t.end()) continue;
        auto get = [&](const char* m) {
            auto jt = it->second.find(m);
            return jt == it->second.end() ? std::string("-") : strprintf("%.2f", jt->second.at(reported_difficulty()));
        };
        out += strprintf("%s %s@%.2f %s: BEV %s 3D %s\n", c.name.c_str(), r40 ? "AP_R40" : "AP_R11", c.overlap[0][k3d],
                         eval_mode == "overall" ? "overall (dummy 2-D boxes; the Moderate column, = Easy = Hard)"
                                                : "moderate",
                         get("bev").c_str(), get("3d").c_str());
    }
    return out;
}

std::string eval_json(const EvalResult& r, bool r40, const std::vector<RangeResult>& ranges,
                      const EvalProtocol* protocol) {
    const ApTable t = ap_table(r, r40);
    std::vector<ApTable> rt;
    for (const RangeResult& rr : ranges) rt.push_back(ap_table(rr.result, r40));
    std::string out = "{";
    bool first = true;
    for (const ClassResult& c : r.classes) {  // keep the --classes order
        auto it = t.find(c.name);
        if (it == t.end()) continue;
        out += strprintf("%s\n  \"%s\": {", first ? "" : ",", c.name.c_str());
        append_metrics(&out, it->second, "    ");
        if (!ranges.empty()) {
            out += ",\n    \"by_range\": {";
            for (size_t k = 0; k < ranges.size(); ++k) {
                out += strprintf("%s\n      \"%s\": {", k ? "," : "", ranges[k].label.c_str());
                auto jt = rt[k].find(c.name);
                if (jt != rt[k].end()) append_metrics(&out, jt->second, "        ");
                out += "}";
            }
            out += "}";
        }
        out += "}";
        first = false;
    }
    if (protocol) {
        out += strprintf("%s\n  \"protocol\": {\"eval_mode\": \"%s\", \"metric\": \"%s\", \"reported_difficulty\": "
                         "\"%s\", \"frames\": %zu",
                         first ? "" : ",", protocol->eval_mode.c_str(), r40 ? "AP_R40" : "AP_R11", reported_difficulty(),
                         r.num_frames);
        for (const auto& [k, v] : protocol->settings) out += strprintf(", \"%s\": %s", k.c_str(), v.c_str());
        out += "},\n  \"reported\": {";
        bool first_cls = true;
        for (const ClassResult& c : r.classes) {
            auto it = t.find(c.name);
            if (it == t.end()) continue;
            std::string ms;
            for (const char* m : {"bev", "3d"}) {
                auto jt = it->second.find(m);
                if (jt == it->second.end()) continue;
                ms += strprintf("%s\"%s\": %.4f", ms.empty() ? "" : ", ", m, jt->second.at(reported_difficulty()));
            }
            out += strprintf("%s\"%s\": {%s}", first_cls ? "" : ", ", c.name.c_str(), ms.c_str());
            first_cls = false;
        }
        out += "}";
    }
    out += "\n}\n";
    return out;
}

std::string closed_gap_report(const ApTable& source, const ApTable& oracle, const ApTable& model) {
    std::string out = strprintf("%-12s %-5s %-9s %9s %9s %9s %11s\n", "class", "metric", "difficulty",
                                "source", "oracle", "model", "closed_gap");
    int rows = 0;
    for (const auto& [cls, metrics] : model)
        for (const std::string metric : {"bbox", "bev", "3d", "aos"})
            for (const char* d : {"easy", "moderate", "hard"}) {
                if (!metrics.count(metric)) continue;
                auto get = [&](const ApTable& t, double* v) {
                    auto a = t.find(cls);
                    if (a == t.end()) return false;
                    auto b = a->second.find(metric);
                    if (b == a->second.end()) return false;
                    auto c = b->second.find(d);
                    if (c == b->second.end()) return false;
                    *v = c->second;
                    return true;
                };
                double s, o, m;
                if (!get(source, &s) || !get(oracle, &o) || !get(model, &m)) continue;
                const std::string gap = std::fabs(o - s) > 1e-12
                                            ? strprintf("%.2f %%", (m - s) / (o - s) * 100)
                                            : std::string("n/a");
                out += strprintf("%-12s %-5s  %-9s %9.2f %9.2f %9.2f %11s\n", cls.c_str(),
                                 metric.c_str(), d, s, o, m, gap.c_str());
                ++rows;
            }
    LSF_CHECK(rows > 0, "closed gap: the three reports share no class / metric / difficulty entry");
    return out;
}

}  // namespace lsf::eval
