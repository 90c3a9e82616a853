// The KITTI object evaluation (see kitti_eval.h): devkit cleanData / computeStatistics /
// getThresholds / eval_class, with OpenPCDet's two overlap sets and printed table.
// Matching is per frame and independent, so frames run in parallel; per-frame results are
// reduced in frame order, which keeps the numbers independent of the thread count.
#include "lib/eval/kitti_eval.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <strings.h>

#include "lib/core/check.h"
#include "lib/geometry/iou.h"

namespace lsf::eval {
namespace {

// OpenPCDet class table (get_official_eval_result): Car, Pedestrian, Cyclist, Van, Person_sitting, Truck.
const char* const kClassNames[6] = {"Car", "Pedestrian", "Cyclist", "Van", "Person_sitting", "Truck"};
const double kOverlap07[3][6] = {{0.7, 0.5, 0.5, 0.7, 0.5, 0.7},
                                 {0.7, 0.5, 0.5, 0.7, 0.5, 0.7},
                                 {0.7, 0.5, 0.5, 0.7, 0.5, 0.7}};
const double kOverlap05[3][6] = {{0.7, 0.5, 0.5, 0.7, 0.5, 0.5},
                                 {0.5, 0.25, 0.25, 0.5, 0.25, 0.5},
                                 {0.5, 0.25, 0.25, 0.5, 0.25, 0.5}};
const double kMinHeight[3] = {40, 25, 25};
const int kMaxOcclusion[3] = {0, 1, 2};
const double kMaxTruncation[3] = {0.15, 0.3, 0.5};

bool iequals(const std::string& a, const char* b) { return strcasecmp(a.c_str(), b) == 0; }

// One frame's objects relevant to (class, difficulty): indices into the frame's gt / det lists
// with flag != -1 (0 valid, 1 ignored), in file order, plus the DontCare boxes.
struct Clean {
    std::vector<int> gt, gt_flag, det, det_flag, dc;
    int num_valid = 0;
};

Clean clean_frame(const std::vector<KittiObject>& gt, const std::vector<KittiObject>& det,
                  const std::string& cls, int diff, const EvalOptions& opt) {
    Clean c;
    const bool ranged = opt.range_max > 0;
    auto outside = [&](const CameraBox& b) {
        const double d = std::hypot(b.x, b.z);
        return d < opt.range_min || d >= opt.range_max;
    };
    for (size_t i = 0; i < gt.size(); ++i) {
        const KittiObject& g = gt[i];
        int valid_class = -1;
        if (iequals(g.type, cls.c_str())) valid_class = 1;
        else if (iequals(cls, "Pedestrian") && iequals(g.type, "Person_sitting")) valid_class = 0;
        else if (iequals(cls, "Car") && iequals(g.type, "Van")) valid_class = 0;
        const double height = g.bbox[3] - g.bbox[1];
        bool ignore = g.occluded > kMaxOcclusion[diff] || g.truncated > kMaxTruncation[diff] ||
                      height <= kMinHeight[diff];
        if (ranged && outside(g.box)) ignore = true;
        int flag = -1;
        if (valid_class == 1 && !ignore) {
            flag = 0;
            ++c.num_valid;
        } else if (valid_class == 0 || (ignore && valid_class == 1)) {
            flag = 1;
        }
        if (flag != -1) {
            c.gt.push_back(static_cast<int>(i));
            c.gt_flag.push_back(flag);
        }
        if (iequals(g.type, "DontCare")) c.dc.push_back(static_cast<int>(i));
    }
    for (size_t j = 0; j < det.size(); ++j) {
        const KittiObject& d = det[j];
        const bool valid_class = iequals(d.type, cls.c_str());
        // The devkit truncates the detection height to an int before comparing (docs/eval.md, convention 2).
        const int height = static_cast<int>(std::fabs(d.bbox[1] - d.bbox[3]));
        int flag = -1;
        if (height < kMinHeight[diff]) flag = 1;
        else if (valid_class) flag = (ranged && outside(d.box)) ? 1 : 0;
        if (flag != -1) {
            c.det.push_back(static_cast<int>(j));
            c.det_flag.push_back(flag);
        }
    }
    return c;
}

struct Stats {
    int tp = 0, fp = 0, fn = 0;
    double similarity = -1;  // -1: no TP and no FP (not accumulated)
};

// devkit computeStatistics. ov: (n_det, n_gt) overlaps of the frame, row-major.
Stats compute_statistics(const std::vector<KittiObject>& gt, const std::vector<KittiObject>& det,
                         const Clean& c, const std::vector<double>& ov, Metric metric,
                         double min_overlap, double thresh, bool compute_fp, bool compute_aos,
                         std::vector<double>* tp_scores) {
    const size_t ngt = gt.size(), nd = c.det.size();
    Stats s;
    if (c.gt.empty() && (!compute_fp || nd == 0)) return s;  // nothing can be counted
    // Per-thread scratch (this runs ~10^7 times per evaluation).
    static thread_local std::vector<char> assigned, below;
    static thread_local std::vector<double> delta;
    assigned.assign(nd, 0);
    below.assign(nd, 0);
    delta.clear();
    if (compute_fp)
        for (size_t k = 0; k < nd; ++k) below[k] = det[c.det[k]].score < thresh;
    const double kNoDetection = -10000000;
    for (size_t gi = 0; gi < c.gt.size(); ++gi) {
        const int i = c.gt[gi];
        int det_k = -1;
        double valid = kNoDetection, max_overlap = 0;
        bool assigned_ignored = false;
        for (size_t k = 0; k < nd; ++k) {
            if (assigned[k] || below[k]) continue;
            const double o = ov[static_cast<size_t>(c.det[k]) * ngt + i];
            if (!(o > min_overlap)) continue;
            const double score = det[c.det[k]].score;
            if (!compute_fp) {
                if (score > valid) {
                    det_k = static_cast<int>(k);
                    valid = score;
                }
            } else if ((o > max_overlap || assigned_ignored) && c.det_flag[k] == 0) {
                max_overlap = o;
                det_k = static_cast<int>(k);
                valid = 1;
                assigned_ignored = false;
            } else if (valid == kNoDetection && c.det_flag[k] == 1) {
                det_k = static_cast<int>(k);
                valid = 1;
                assigned_ignored = true;
            }
        }
        if (det_k < 0) {
            if (c.gt_flag[gi] == 0) ++s.fn;
        } else if (c.gt_flag[gi] == 1 || c.det_flag[det_k] == 1) {
            assigned[det_k] = 1;
        } else {
            ++s.tp;
            if (tp_scores) tp_scores->push_back(det[c.det[det_k]].score);
            if (compute_aos) delta.push_back(gt[i].alpha - det[c.det[det_k]].alpha);
            assigned[det_k] = 1;
        }
    }
    if (compute_fp) {
        for (size_t k = 0; k < nd; ++k)
            if (!assigned[k] && c.det_flag[k] == 0 && !below[k]) ++s.fp;
        int nstuff = 0;
        if (metric == kBbox) {
            for (int dci : c.dc) {
                const auto& dcb = gt[dci].bbox;
                for (size_t k = 0; k < nd; ++k) {
                    if (assigned[k] || c.det_flag[k] != 0 || below[k]) continue;
                    // Intersection over the detection's own area (criterion 0), strict.
                    const auto& b = det[c.det[k]].bbox;
                    const double w = std::min(b[2], dcb[2]) - std::max(b[0], dcb[0]);
                    const double h = std::min(b[3], dcb[3]) - std::max(b[1], dcb[1]);
                    if (w <= 0 || h <= 0) continue;
                    const double o = w * h / ((b[2] - b[0]) * (b[3] - b[1]));
                    if (o > min_overlap) {
                        assigned[k] = 1;
                        ++nstuff;
                    }
                }
            }
        }
        s.fp -= nstuff;
        if (compute_aos && (s.tp > 0 || s.fp > 0)) {
            double sum = 0;
            for (double d : delta) sum += (1.0 + std::cos(d)) / 2.0;
            s.similarity = sum;
        }
    }
    return s;
}

// Overlap matrix (n_det, n_gt) of one frame for a metric.
std::vector<double> frame_overlaps(const std::vector<KittiObject>& gt,
                                   const std::vector<KittiObject>& det, Metric m) {
    std::vector<double> ov(det.size() * gt.size(), 0.0);
    for (size_t j = 0; j < det.size(); ++j)
        for (size_t i = 0; i < gt.size(); ++i) {
            double o = 0;
            if (m == kBbox) o = image_box_iou(det[j].bbox, gt[i].bbox);
            else if (m == kBev) o = camera_bev_iou(det[j].box, gt[i].box);
            else o = camera_3d_iou(det[j].box, gt[i].box);
            ov[j * gt.size() + i] = o;
        }
    return ov;
}

int class_index(const std::string& name) {
    for (int k = 0; k < 6; ++k)
        if (iequals(name, kClassNames[k])) return k;
    LSF_FAIL("unknown evaluation class '%s' (known: Car, Pedestrian, Cyclist, Van, Person_sitting, "
             "Truck)", name.c_str());
}

}  // namespace

double ap_r40(const Curve& c) {
    double s = 0;
    for (int i = 1; i < kNumSamplePts; ++i) s += c[i];
    return s / 40 * 100;
}

double ap_r11(const Curve& c) {
    double s = 0;
    for (int i = 0; i < kNumSamplePts; i += 4) s += c[i];
    return s / 11 * 100;
}

double image_box_iou(const std::array<double, 4>& a, const std::array<double, 4>& b) {
    const double w = std::min(a[2], b[2]) - std::max(a[0], b[0]);
    const double h = std::min(a[3], b[3]) - std::max(a[1], b[1]);
    if (w <= 0 || h <= 0) return 0.0;
    const double inter = w * h;
    const double uni = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter;
    return uni > 0 ? inter / uni : 0.0;
}

// Camera BEV rectangle: corners x = x0 + cos(ry) dl + sin(ry) dw, z = z0 - sin(ry) dl + cos(ry) dw,
// i.e. a RotRect in the (x, z) plane with angle -ry.
static RotRect cam_rect(const CameraBox& b) { return {b.x, b.z, b.l, b.w, -b.ry}; }

double camera_bev_iou(const CameraBox& a, const CameraBox& b) {
    const double inter = rect_intersection_area(cam_rect(a), cam_rect(b));
    if (inter <= 0) return 0.0;
    const double uni = std::fabs(a.l * a.w) + std::fabs(b.l * b.w) - inter;
    return uni > 0 ? inter / uni : 0.0;
}

double camera_3d_iou(const CameraBox& a, const CameraBox& b) {
    const double iy = std::min(a.y, b.y) - std::max(a.y - a.h, b.y - b.h);
    if (iy <= 0) return 0.0;
    const double inter = rect_intersection_area(cam_rect(a), cam_rect(b)) * iy;
    if (inter <= 0) return 0.0;
    const double uni = std::fabs(a.l * a.w * a.h) + std::fabs(b.l * b.w * b.h) - inter;
    return uni > 0 ? inter / uni : 0.0;
}

std::vector<double> kitti_thresholds(std::vector<double> v, int num_gt) {
    std::sort(v.begin(), v.end(), [](double a, double b) { return a > b; });
    std::vector<double> t;
    double current_recall = 0;
    const double n = num_gt;
    for (size_t i = 0; i < v.size(); ++i) {
        const double l_recall = static_cast<double>(i + 1) / n;
        const bool last = i + 1 == v.size();
        const double r_recall = last ? l_recall : static_cast<double>(i + 2) / n;
        if ((r_recall - current_recall) < (current_recall - l_recall) && !last) continue;
        t.push_back(v[i]);
        current_recall += 1.0 / (kNumSamplePts - 1.0);
    }
    return t;
}

namespace {

// Frames are processed in fixed chunks; per-chunk partial sums are reduced in chunk order, so
// the floating-point AOS sums do not depend on the thread count or the schedule.
constexpr size_t kChunk = 64;

// One precision curve: (class, difficulty, metric, overlap set) of devkit eval_class.
struct CurveJob {
    size_t cls;  // index into EvalResult::classes
    int diff, metric, set;
    double min_overlap;
    bool aos;
};

struct Acc {
    long long tp = 0, fp = 0;
    double sim = 0;
};

// Pass 2 of one curve on one frame: add TP / FP / similarity per threshold to acc.
void accumulate_frame(const std::vector<KittiObject>& gt, const std::vector<KittiObject>& det,
                      const Clean& c, const std::vector<double>& ov, const CurveJob& job,
                      const std::vector<double>& thr, Acc* acc) {
    // The statistics depend on the threshold only through the set of detections with
    // score >= t; the sets are nested, so their size identifies them: reuse when unchanged.
    long long prev_count = -1;
    Stats prev;
    for (size_t t = 0; t < thr.size(); ++t) {
        long long count = 0;
        for (int j : c.det) count += det[j].score >= thr[t];
        if (count != prev_count) {
            prev = compute_statistics(gt, det, c, ov, static_cast<Metric>(job.metric),
                                      job.min_overlap, thr[t], true, job.aos, nullptr);
            prev_count = count;
        }
        acc[t].tp += prev.tp;
        acc[t].fp += prev.fp;
        if (prev.similarity != -1) acc[t].sim += prev.similarity;
    }
}

// Precision / AOS curve from the per-threshold totals (devkit: max over [i, end)).
void finish_curve(const std::vector<Acc>& tot, bool aos, Curve* precision, Curve* orient) {
    precision->fill(0);
    if (aos) orient->fill(0);
    for (size_t t = 0; t < tot.size(); ++t) {
        const long long n = tot[t].tp + tot[t].fp;
        (*precision)[t] = n > 0 ? static_cast<double>(tot[t].tp) / static_cast<double>(n) : 0.0;
        if (aos) (*orient)[t] = n > 0 ? tot[t].sim / static_cast<double>(n) : 0.0;
    }
    for (size_t t = 0; t < tot.size(); ++t) {
        (*precision)[t] = *std::max_element(precision->begin() + t, precision->end());
        if (aos) (*orient)[t] = *std::max_element(orient->begin() + t, orient->end());
    }
}

ClassResult make_class(const std::string& name, const std::vector<std::vector<KittiObject>>& det) {
    const int ci = class_index(name);
    ClassResult cr;
    cr.name = kClassNames[ci];
    for (int m = 0; m < 3; ++m) {
        cr.overlap[0][m] = kOverlap07[m][ci];
        cr.overlap[1][m] = kOverlap05[m][ci];
    }
    for (const auto& fr : det)
        for (const auto& d : fr) {
            if (!iequals(d.type, cr.name.c_str())) continue;
            const CameraBox& b = d.box;
            if (d.bbox[0] >= 0) cr.eval_image = true;
            if (b.x != -1000 && b.z != -1000 && b.w > 0 && b.l > 0) cr.eval_bev = true;
            if (b.x != -1000 && b.y != -1000 && b.z != -1000 && b.h > 0 && b.w > 0 && b.l > 0)
                cr.eval_3d = true;
        }
    cr.evaluated = cr.eval_image || cr.eval_bev || cr.eval_3d;
    return cr;
}

}  // namespace

namespace {

// Everything the two passes share. clean[cls][diff][frame], ov[metric][frame].
struct EvalState {
    const std::vector<std::vector<KittiObject>>& gt;
    const std::vector<std::vector<KittiObject>>& det;
    std::vector<CurveJob> jobs;
    std::vector<size_t> active;  // indices of evaluated classes
    std::vector<std::array<std::vector<Clean>, 3>> clean;
    std::array<std::vector<std::vector<double>>, 3> ov;
    size_t nf = 0, nchunks = 0;
};

// Parallel region 1: overlaps, cleaning and the threshold pass (t = 0, highest-score matches);
// returns each curve's thresholds and fills num_valid_gt.
std::vector<std::vector<double>> threshold_pass(EvalState& s, const EvalOptions& opt, EvalResult* r) {
    const size_t nj = s.jobs.size();
    std::vector<std::vector<std::vector<double>>> scores(nj, std::vector<std::vector<double>>(s.nchunks));
#pragma omp parallel for schedule(dynamic, 1)
    for (long long ch = 0; ch < static_cast<long long>(s.nchunks); ++ch)
        for (size_t f = ch * kChunk; f < std::min<size_t>(s.nf, (ch + 1) * kChunk); ++f) {
            for (int m = 0; m < 3; ++m)
                s.ov[m][f] = frame_overlaps(s.gt[f], s.det[f], static_cast<Metric>(m));
            for (size_t a : s.active)
                for (int diff = 0; diff < 3; ++diff)
                    s.clean[a][diff][f] = clean_frame(s.gt[f], s.det[f], r->classes[a].name, diff, opt);
            for (size_t j = 0; j < nj; ++j) {
                const CurveJob& job = s.jobs[j];
                compute_statistics(s.gt[f], s.det[f], s.clean[job.cls][job.diff][f], s.ov[job.metric][f],
                                   static_cast<Metric>(job.metric), job.min_overlap, 0.0, false,
                                   false, &scores[j][ch]);
            }
        }
    for (size_t a : s.active)
        for (int diff = 0; diff < 3; ++diff) {
            int n = 0;
            for (const Clean& c : s.clean[a][diff]) n += c.num_valid;
            for (int m = 0; m < 3; ++m) r->classes[a].num_valid_gt[m][diff] = n;
        }
    std::vector<std::vector<double>> thr(nj);
    for (size_t j = 0; j < nj; ++j) {
        std::vector<double> all;
        for (const auto& sc : scores[j]) all.insert(all.end(), sc.begin(), sc.end());
        const CurveJob& job = s.jobs[j];
        thr[j] = kitti_thresholds(std::move(all), r->classes[job.cls].num_valid_gt[job.metric][job.diff]);
        LSF_CHECK(thr[j].size() <= static_cast<size_t>(kNumSamplePts),
                  "kitti eval: %zu thresholds > 41", thr[j].size());
    }
    return thr;
}

// Parallel region 2: the precision pass at every threshold, summed per chunk, then reduced in
// chunk order into the curves.
void precision_pass(const EvalState& s, const std::vector<std::vector<double>>& thr, EvalResult* r) {
    const size_t nj = s.jobs.size();
    std::vector<std::vector<std::vector<Acc>>> part(nj, std::vector<std::vector<Acc>>(s.nchunks));
#pragma omp parallel for schedule(dynamic, 1)
    for (long long ch = 0; ch < static_cast<long long>(s.nchunks); ++ch)
        for (size_t j = 0; j < nj; ++j) {
            const CurveJob& job = s.jobs[j];
            part[j][ch].assign(thr[j].size(), Acc());
            for (size_t f = ch * kChunk; f < std::min<size_t>(s.nf, (ch + 1) * kChunk); ++f)
                accumulate_frame(s.gt[f], s.det[f], s.clean[job.cls][job.diff][f], s.ov[job.metric][f],
                                 job, thr[j], part[j][ch].data());
        }
    for (size_t j = 0; j < nj; ++j) {
        std::vector<Acc> tot(thr[j].size());
        for (size_t ch = 0; ch < s.nchunks; ++ch)
            for (size_t t = 0; t < tot.size(); ++t) {
                tot[t].tp += part[j][ch][t].tp;
                tot[t].fp += part[j][ch][t].fp;
                tot[t].sim += part[j][ch][t].sim;
            }
        const CurveJob& job = s.jobs[j];
        ClassResult& cr = r->classes[job.cls];
        Curve unused;
        finish_curve(tot, job.aos, &cr.precision[job.set][job.metric][job.diff],
                     job.aos ? &cr.aos[job.set][job.diff] : &unused);
    }
}

}  // namespace

EvalResult evaluate_kitti(const std::vector<std::vector<KittiObject>>& gt,
                          const std::vector<std::vector<KittiObject>>& det, const EvalOptions& opt) {
    LSF_CHECK(gt.size() == det.size(), "evaluate_kitti: %zu label frames but %zu result frames",
              gt.size(), det.size());
    EvalResult r;
    r.num_frames = gt.size();
    bool any_det = false, alpha_ok = true;
    for (const auto& fr : det)
        for (const auto& d : fr) {
            any_det = true;
            if (d.alpha == -10) alpha_ok = false;
        }
    r.compute_aos = any_det && alpha_ok;
    for (const std::string& name : opt.classes) r.classes.push_back(make_class(name, det));

    EvalState s{gt, det, {}, {}, {}, {}, gt.size(), (gt.size() + kChunk - 1) / kChunk};
    s.clean.resize(r.classes.size());
    for (auto& v : s.ov) v.resize(s.nf);
    for (size_t a = 0; a < r.classes.size(); ++a) {
        if (!r.classes[a].evaluated) continue;
        s.active.push_back(a);
        for (auto& v : s.clean[a]) v.resize(s.nf);
        for (int diff = 0; diff < 3; ++diff)
            for (int m = 0; m < 3; ++m)
                for (int set = 0; set < 2; ++set)
                    s.jobs.push_back({a, diff, m, set, r.classes[a].overlap[set][m],
                                      m == kBbox && r.compute_aos});
    }
    const std::vector<std::vector<double>> thr = threshold_pass(s, opt, &r);
    precision_pass(s, thr, &r);
    return r;
}

std::string format_openpcdet_table(const EvalResult& r) {
    std::string out;
    const char* rows[3] = {"bbox AP:", "bev  AP:", "3d   AP:"};
    for (const ClassResult& c : r.classes) {
        if (!c.evaluated) continue;
        for (int set = 0; set < 2; ++set) {
            for (int r40 = 0; r40 < 2; ++r40) {
                out += strprintf("%s %s@%.2f, %.2f, %.2f:\n", c.name.c_str(), r40 ? "AP_R40" : "AP",
                                 c.overlap[set][0], c.overlap[set][1], c.overlap[set][2]);
                for (int m = 0; m < 3; ++m) {
                    double v[3];
                    for (int d = 0; d < 3; ++d)
                        v[d] = r40 ? ap_r40(c.precision[set][m][d]) : ap_r11(c.precision[set][m][d]);
                    out += strprintf("%s%.4f, %.4f, %.4f\n", rows[m], v[0], v[1], v[2]);
                }
                if (r.compute_aos) {
                    double v[3];
                    for (int d = 0; d < 3; ++d)
                        v[d] = r40 ? ap_r40(c.aos[set][d]) : ap_r11(c.aos[set][d]);
                    out += strprintf("aos  AP:%.2f, %.2f, %.2f\n", v[0], v[1], v[2]);
                }
            }
        }
    }
    return out;
}

}  // namespace lsf::eval
