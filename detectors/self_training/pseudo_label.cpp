// ST3D pseudo-labels: see pseudo_label.h.
#include "detectors/self_training/pseudo_label.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>

#include "lib/core/check.h"
#include "lib/geometry/iou.h"
#include "lib/io/io_util.h"

namespace lsf::det {

FramePseudoLabels pseudo_labels_from_detections(const Detections& d, const std::vector<double>& score_thresh,
                                                const std::vector<double>& neg_thresh) {
    FramePseudoLabels out;
    for (size_t i = 0; i < d.boxes.size(); ++i) {
        const int k = d.labels[i];
        LSF_CHECK(k >= 1 && size_t(k) <= score_thresh.size(), "pseudo-labels: detection label %d outside 1..%zu", k,
                  score_thresh.size());
        const float s = d.scores[i];
        if (!neg_thresh.empty() && double(s) < neg_thresh[size_t(k - 1)]) continue;
        out.push_back({d.boxes[i], double(s) < score_thresh[size_t(k - 1)] ? -k : k, s, 0});
    }
    return out;
}

FramePseudoLabels consistency_ensemble(const FramePseudoLabels& old, const FramePseudoLabels& cur,
                                       const MemoryEnsembleConfig& cfg) {
    if (cur.empty()) {
        FramePseudoLabels a = old;
        for (PseudoBox& b : a) ++b.counter;
        return a;
    }
    if (old.empty()) return cur;
    std::vector<Box3D> ba, bb;
    for (const PseudoBox& p : old) ba.push_back(p.box);
    for (const PseudoBox& p : cur) bb.push_back(p.box);
    const std::vector<double> iou = iou_matrix(ba, bb, IouKind::k3d);  // (A, B)
    const size_t A = old.size(), B = cur.size();
    FramePseudoLabels merged = old;
    for (size_t i = 0; i < A; ++i) {
        size_t best = 0;
        for (size_t j = 1; j < B; ++j)
            if (iou[i * B + j] > iou[i * B + best]) best = j;
        if (iou[i * B + best] >= cfg.iou_thresh) {
            if (old[i].score < cur[best].score) merged[i] = cur[best];
            merged[i].counter = 0;
        } else if (cfg.memory_voting.enabled) {
            ++merged[i].counter;
        }
    }
    if (cfg.memory_voting.enabled) {
        FramePseudoLabels kept;
        for (PseudoBox p : merged) {
            if (p.counter >= cfg.memory_voting.rm_thresh) continue;
            if (p.counter >= cfg.memory_voting.ignore_thresh) p.label = -std::abs(p.label);
            kept.push_back(p);
        }
        merged = std::move(kept);
    }
    for (size_t j = 0; j < B; ++j) {
        double best = 0;
        for (size_t i = 0; i < A; ++i) best = std::max(best, iou[i * B + j]);
        if (best < cfg.iou_thresh) merged.push_back(cur[j]);
    }
    return merged;
}

FramePseudoLabels memory_ensemble(const FramePseudoLabels& old, const FramePseudoLabels& cur,
                                  const MemoryEnsembleConfig& cfg) {
    std::set<int> classes;
    for (const PseudoBox& p : old) classes.insert(std::abs(p.label));
    for (const PseudoBox& p : cur) classes.insert(std::abs(p.label));
    if (classes.empty()) return old;
    if (classes.size() == 1) return consistency_ensemble(old, cur, cfg);
    FramePseudoLabels out;
    for (int k : classes) {
        FramePseudoLabels a, b;
        for (const PseudoBox& p : old)
            if (std::abs(p.label) == k) a.push_back(p);
        for (const PseudoBox& p : cur)
            if (std::abs(p.label) == k) b.push_back(p);
        const FramePseudoLabels m = consistency_ensemble(a, b, cfg);
        out.insert(out.end(), m.begin(), m.end());
    }
    return out;
}

namespace {
constexpr const char* kHeader = "lsf-st3d-pseudo-labels 1";
std::string fmt(double v) { return strprintf("%.17g", v); }  // round-trips a double (and a float)
}  // namespace

std::string pseudo_labels_to_text(const PseudoLabelSet& s) {
    std::string t = std::string(kHeader) + "\n# per frame: 'frame ID N', then N lines "
                    "'x y z dx dy dz heading label score counter' (label -k = ignored box of class k)\n";
    t += strprintf("epoch %d\nframes %zu\n", s.epoch, s.frames.size());
    for (const auto& [id, boxes] : s.frames) {
        t += strprintf("frame %s %zu\n", id.c_str(), boxes.size());
        for (const PseudoBox& p : boxes) {
            const Box3D& b = p.box;
            t += fmt(b.x) + " " + fmt(b.y) + " " + fmt(b.z) + " " + fmt(b.l) + " " + fmt(b.w) + " " + fmt(b.h) + " " +
                 fmt(b.yaw) + " " + std::to_string(p.label) + " " + fmt(p.score) + " " + std::to_string(p.counter) +
                 "\n";
        }
    }
    return t;
}

void write_pseudo_labels(const std::string& path, const PseudoLabelSet& s) {
    write_file_atomic(path, pseudo_labels_to_text(s));
}

PseudoLabelSet read_pseudo_labels(const std::string& path) {
    LSF_CHECK(file_exists(path), "pseudo-labels: %s does not exist", path.c_str());
    const std::vector<std::string> lines = split_lines(read_file_text(path));
    size_t n = 0;  // the next line
    auto fail = [&](const std::string& msg) -> void {
        throw Error(strprintf("%s:%zu: %s", path.c_str(), n, msg.c_str()));
    };
    auto next = [&]() -> std::vector<std::string> {
        while (n < lines.size()) {
            const std::string& l = lines[n++];
            if (l.empty() || l[0] == '#') continue;
            std::vector<std::string> tok;
            std::istringstream ss(l);
            for (std::string w; ss >> w;) tok.push_back(w);
            if (!tok.empty()) return tok;
        }
        ++n;
        fail("unexpected end of file");
        return {};
    };
    auto integer = [&](const std::string& t, const char* what) {
        long long v = 0;
        if (!parse_int(t, &v)) fail(strprintf("%s '%s' is not an integer", what, t.c_str()));
        return v;
    };
    auto real = [&](const std::string& t) {
        double v = 0;
        if (!parse_double(t, &v) || !std::isfinite(v)) fail("'" + t + "' is not a finite number");
        return v;
    };
    PseudoLabelSet s;
    if (lines.empty() || lines[0] != kHeader) {
        n = 1;
        fail(std::string("not a pseudo-label file (the first line must be '") + kHeader + "')");
    }
    n = 1;
    std::vector<std::string> t = next();
    if (t.size() != 2 || t[0] != "epoch") fail("expected 'epoch E'");
    s.epoch = int(integer(t[1], "epoch"));
    t = next();
    if (t.size() != 2 || t[0] != "frames") fail("expected 'frames N'");
    const long long frames = integer(t[1], "frame count");
    for (long long f = 0; f < frames; ++f) {
        t = next();
        if (t.size() != 3 || t[0] != "frame") fail("expected 'frame ID N'");
        const long long m = integer(t[2], "box count");
        if (m < 0) fail("negative box count");
        if (s.frames.count(t[1])) fail("frame " + t[1] + " listed twice");
        FramePseudoLabels& boxes = s.frames[t[1]];
        for (long long j = 0; j < m; ++j) {
            const std::vector<std::string> b = next();
            if (b.size() != 10) fail(strprintf("a box needs 10 values, %zu given", b.size()));
            PseudoBox p;
            p.box = {real(b[0]), real(b[1]), real(b[2]), real(b[3]), real(b[4]), real(b[5]), real(b[6])};
            p.label = int(integer(b[7], "label"));
            if (p.label == 0) fail("label 0 (positive k or ignored -k expected)");
            p.score = float(real(b[8]));
            p.counter = int(integer(b[9], "counter"));
            boxes.push_back(p);
        }
    }
    for (; n < lines.size(); ++n)
        if (!lines[n].empty() && lines[n][0] != '#' && lines[n].find_first_not_of(" \t\r") != std::string::npos) {
            ++n;
            fail("text after the last frame");
        }
    return s;
}

uint64_t file_fingerprint(const std::string& path) {
    const std::string t = read_file_text(path);
    uint64_t h = 1469598103934665603ull;
    for (unsigned char c : t) h = (h ^ c) * 1099511628211ull;
    return h;
}

PseudoLabelCounts count_pseudo_labels(const PseudoLabelSet& s) {
    PseudoLabelCounts c;
    for (const auto& [id, boxes] : s.frames) {
        ++c.frames;
        for (const PseudoBox& p : boxes) (p.label > 0 ? c.positive : c.ignored) += 1;
    }
    return c;
}

bool is_pseudo_label_epoch(const SelfTrainConfig& s, int epoch) {
    if (std::find(s.update_pseudo_label.begin(), s.update_pseudo_label.end(), epoch) != s.update_pseudo_label.end())
        return true;
    return epoch > 0 && epoch % s.update_pseudo_label_interval == 0;
}

int prog_aug_level(const SelfTrainConfig& s, int epoch) {
    if (!s.prog_aug.enabled) return 0;
    int level = 0;
    for (int e : s.prog_aug.update_aug) level += e <= epoch;
    return level;
}

DataAugmentorConfig prog_aug_config(const DataAugmentorConfig& base, double scale, int level) {
    DataAugmentorConfig c = base;
    if (level == 0) return c;
    const double f = std::pow(scale, level);
    for (AugmentorConfig& a : c.aug_config_list) {
        std::vector<double>* r = nullptr;
        double centre = 0;
        if (a.name == "random_object_scaling") r = &a.scale_uniform_noise, centre = 1;
        else if (a.name == "random_object_rotation") r = &a.rot_uniform_noise;
        else if (a.name == "random_world_rotation") r = &a.world_rot_angle;
        else if (a.name == "random_world_scaling") r = &a.world_scale_range, centre = 1;
        if (!r) continue;
        LSF_CHECK(r->size() == 2 && std::abs((centre - (*r)[0]) - ((*r)[1] - centre)) < 1e-6,
                  "SELF_TRAIN.PROG_AUG: the %s range of %s must be [c - d, c + d] around %g", a.name.c_str(),
                  "DATA_CONFIG_TAR.DATA_AUGMENTOR", centre);
        const double half = ((*r)[1] - centre) * f;
        *r = {centre - half, centre + half};
    }
    return c;
}

}  // namespace lsf::det
