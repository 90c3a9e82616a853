// PA-AUG operators (part_aware.h). Points are held per box as normalised coordinates during the
// pass; the frame is rebuilt once at the end: background points, then each box's points.
#include "lib/augment/part_aware.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "lib/core/check.h"
#include "lib/geometry/transforms.h"

namespace lsf::augment {

int part_count(const std::string& name) { return name == "Pedestrian" || name == "Cyclist" ? 4 : 8; }

int part_of(const std::string& name, double u, double v, double w) {
    int iu = u >= 0.5, iv = v >= 0.5, iw = w >= 0.5;
    return part_count(name) == 4 ? iu * 2 + iw : iu * 4 + iv * 2 + iw;
}

namespace {

// A point of a box in normalised coordinates, with its extra features and ring.
struct BoxPoint {
    double u, v, w;
    std::vector<float> feat;  // columns 3.. of the point
    uint8_t ring = 0;
};

struct BoxPoints {
    std::vector<BoxPoint> pts;
    bool had_points = false;
};

BoxPoint to_box(const Box3D& b, const float* p, int dim, uint8_t ring) {
    double c = std::cos(b.yaw), s = std::sin(b.yaw), dx = p[0] - b.x, dy = p[1] - b.y;
    BoxPoint q;
    q.u = (dx * c + dy * s) / b.l + 0.5;
    q.v = (-dx * s + dy * c) / b.w + 0.5;
    q.w = (p[2] - b.z) / b.h + 0.5;
    q.feat.assign(p + 3, p + dim);
    q.ring = ring;
    return q;
}

void from_box(const Box3D& b, const BoxPoint& q, std::vector<float>* out) {
    double c = std::cos(b.yaw), s = std::sin(b.yaw), lx = (q.u - 0.5) * b.l, ly = (q.v - 0.5) * b.w;
    out->push_back(float(b.x + lx * c - ly * s));
    out->push_back(float(b.y + lx * s + ly * c));
    out->push_back(float(b.z + (q.w - 0.5) * b.h));
    out->insert(out->end(), q.feat.begin(), q.feat.end());
}

int part(const std::string& name, const BoxPoint& q) { return part_of(name, q.u, q.v, q.w); }

std::vector<BoxPoint> take_part(const std::vector<BoxPoint>& pts, const std::string& name, int k) {
    std::vector<BoxPoint> r;
    for (const BoxPoint& q : pts)
        if (part(name, q) == k) r.push_back(q);
    return r;
}

// Farthest-point sampling of m of the points (in normalised coordinates scaled by the box size).
std::vector<BoxPoint> farthest_points(const std::vector<BoxPoint>& pts, size_t m, const Box3D& b) {
    std::vector<double> d(pts.size(), std::numeric_limits<double>::infinity());
    std::vector<BoxPoint> r;
    size_t cur = 0;
    for (size_t it = 0; it < m; ++it) {
        r.push_back(pts[cur]);
        size_t best = 0;
        double bd = -1;
        for (size_t i = 0; i < pts.size(); ++i) {
            double du = (pts[i].u - pts[cur].u) * b.l, dv = (pts[i].v - pts[cur].v) * b.w,
                   dw = (pts[i].w - pts[cur].w) * b.h;
            d[i] = std::min(d[i], du * du + dv * dv + dw * dw);
            if (d[i] > bd) {
                bd = d[i];
                best = i;
            }
        }
        cur = best;
    }
    return r;
}

// Swap or mix one random non-empty part of box i with the same part of another same-class box.
void swap_or_mix(std::vector<BoxPoints>& bp, const AugFrame& f, size_t i, bool mix, Rng& rng) {
    const std::string& name = f.names[i];
    std::vector<int> parts;
    for (int k = 0; k < part_count(name); ++k)
        if (!take_part(bp[i].pts, name, k).empty()) parts.push_back(k);
    if (parts.empty()) return;
    int k = parts[size_t(rng.below(parts.size()))];
    std::vector<size_t> donors;
    for (size_t j = 0; j < bp.size(); ++j)
        if (j != i && f.names[j] == name && !take_part(bp[j].pts, name, k).empty()) donors.push_back(j);
    if (donors.empty()) return;
    size_t j = donors[size_t(rng.below(donors.size()))];
    std::vector<BoxPoint> give = take_part(bp[j].pts, name, k);
    if (!mix)
        bp[i].pts.erase(
            std::remove_if(bp[i].pts.begin(), bp[i].pts.end(), [&](const BoxPoint& q) { return part(name, q) == k; }),
            bp[i].pts.end());
    bp[i].pts.insert(bp[i].pts.end(), give.begin(), give.end());
}

void remove_part(BoxPoints* b, const std::string& name, int k) {
    b->pts.erase(std::remove_if(b->pts.begin(), b->pts.end(), [&](const BoxPoint& q) { return part(name, q) == k; }),
                 b->pts.end());
}

void op_dropout(const PartAwareConfig& cfg, const std::string& name, Rng& rng, BoxPoints* b) {
    std::vector<int64_t> perm = rng.permutation(part_count(name));
    int drop = std::min(cfg.dropout_parts, part_count(name));
    for (int d = 0; d < drop; ++d) remove_part(b, name, int(perm[size_t(d)]));
}

void op_sparse(const PartAwareConfig& cfg, const std::string& name, const Box3D& box, Rng& rng, BoxPoints* b) {
    for (int k = 0; k < part_count(name); ++k) {
        if (!rng.bernoulli(cfg.sparse_p)) continue;
        std::vector<BoxPoint> in = take_part(b->pts, name, k);
        if (int(in.size()) <= cfg.sparse_points) continue;
        std::vector<BoxPoint> kept = farthest_points(in, size_t(cfg.sparse_points), box);
        remove_part(b, name, k);
        b->pts.insert(b->pts.end(), kept.begin(), kept.end());
    }
}

void op_jitter(const PartAwareConfig& cfg, const std::string& name, const Box3D& box, Rng& rng, BoxPoints* b) {
    for (int k = 0; k < part_count(name); ++k) {
        if (!rng.bernoulli(cfg.jitter_p)) continue;
        for (BoxPoint& q : b->pts) {
            if (part(name, q) != k) continue;
            double lo[3], hi[3], *c[3] = {&q.u, &q.v, &q.w};
            const double size[3] = {box.l, box.w, box.h};
            for (int a = 0; a < 3; ++a) {  // stay inside the part: [0, 0.5) or [0.5, 1]
                lo[a] = *c[a] >= 0.5 ? 0.5 : 1e-3;
                hi[a] = *c[a] >= 0.5 ? 1 - 1e-3 : 0.5 - 1e-9;
                *c[a] = std::clamp(*c[a] + cfg.jitter_sigma * rng.normal() / size[a], lo[a], hi[a]);
            }
        }
    }
}

void op_noise(const PartAwareConfig& cfg, const std::string& name, Rng& rng, BoxPoints* b) {
    if (b->pts.empty()) return;
    int nk = part_count(name);
    for (int k = 0; k < nk; ++k) {
        if (!rng.bernoulli(cfg.noise_p)) continue;
        int iu = nk == 4 ? k / 2 : k / 4, iv = nk == 4 ? -1 : (k / 2) % 2, iw = k % 2;
        for (int t = 0; t < cfg.noise_points; ++t) {
            BoxPoint q = b->pts[size_t(rng.below(b->pts.size()))];  // features and ring of a box point
            q.u = 0.5 * iu + 0.5 * rng.uniform(0.02, 0.98);
            q.v = iv < 0 ? rng.uniform(0.01, 0.99) : 0.5 * iv + 0.5 * rng.uniform(0.02, 0.98);
            q.w = 0.5 * iw + 0.5 * rng.uniform(0.02, 0.98);
            b->pts.push_back(q);
        }
    }
}

}  // namespace

void part_aware_augment(const PartAwareConfig& cfg, Rng& rng, AugFrame* f) {
    PointCloud& pc = f->points;
    LSF_CHECK(f->names.size() == f->boxes.size(), "pa-aug: %zu names for %zu boxes", f->names.size(), f->boxes.size());
    const size_t nb = f->boxes.size();
    std::vector<int32_t> owner = points_in_boxes(pc.data.data(), size_t(pc.size()), size_t(pc.dim), f->boxes);
    std::vector<BoxPoints> bp(nb);
    std::vector<uint8_t> background(size_t(pc.size()), 0);
    const bool ring = pc.has_ring();
    for (int64_t i = 0; i < pc.size(); ++i) {
        int32_t j = owner[size_t(i)];
        if (j < 0 || f->boxes[size_t(j)].x > cfg.max_x) {
            background[size_t(i)] = 1;
            continue;
        }
        bp[size_t(j)].pts.push_back(to_box(f->boxes[size_t(j)], pc.point(i), pc.dim, ring ? pc.ring[size_t(i)] : 0));
    }
    std::vector<uint8_t> active(nb);
    for (size_t j = 0; j < nb; ++j) {
        bp[j].had_points = !bp[j].pts.empty();
        active[j] = f->boxes[j].x <= cfg.max_x;
    }
    for (size_t j = 0; j < nb; ++j)
        if (active[j] && rng.bernoulli(cfg.dropout_p)) op_dropout(cfg, f->names[j], rng, &bp[j]);
    for (size_t j = 0; j < nb; ++j)
        if (active[j] && rng.bernoulli(cfg.swap_p)) swap_or_mix(bp, *f, j, false, rng);
    for (size_t j = 0; j < nb; ++j)
        if (active[j] && rng.bernoulli(cfg.mix_p)) swap_or_mix(bp, *f, j, true, rng);
    for (size_t j = 0; j < nb; ++j)
        if (active[j]) op_sparse(cfg, f->names[j], f->boxes[j], rng, &bp[j]);
    for (size_t j = 0; j < nb; ++j)
        if (active[j]) op_jitter(cfg, f->names[j], f->boxes[j], rng, &bp[j]);
    for (size_t j = 0; j < nb; ++j)
        if (active[j]) op_noise(cfg, f->names[j], rng, &bp[j]);
    // Rebuild: background points first (file order), then each kept box's points.
    PointCloud out;
    out.dim = pc.dim;
    for (int64_t i = 0; i < pc.size(); ++i)
        if (background[size_t(i)]) {
            out.data.insert(out.data.end(), pc.point(i), pc.point(i) + pc.dim);
            if (ring) out.ring.push_back(pc.ring[size_t(i)]);
        }
    std::vector<uint8_t> keep_box(nb, 1);
    for (size_t j = 0; j < nb; ++j) {
        if (bp[j].had_points && bp[j].pts.empty()) keep_box[j] = 0;  // emptied by dropout
        for (const BoxPoint& q : bp[j].pts) {
            from_box(f->boxes[j], q, &out.data);
            if (ring) out.ring.push_back(q.ring);
        }
    }
    f->points = std::move(out);
    filter_boxes(f, keep_box);
}

namespace {

bool all_digits(const std::string& s) {
    if (s.empty()) return false;
    for (char c : s)
        if (c < '0' || c > '9') return false;
    return true;
}

}  // namespace

PartAwareConfig part_aware_config_from_string(const std::string& s) {
    PartAwareConfig c;
    c.dropout_p = c.swap_p = c.mix_p = c.sparse_p = c.jitter_p = c.noise_p = 0;
    std::vector<std::string> tok;
    for (size_t a = 0; a <= s.size();) {
        size_t b = s.find('_', a);
        if (b == std::string::npos) b = s.size();
        tok.push_back(s.substr(a, b - a));
        a = b + 1;
    }
    const char* const methods[] = {"dropout", "swap", "mix", "sparse", "noise", "jitter", "distance", "random"};
    std::vector<std::string> seen;
    for (size_t i = 0; i < tok.size(); ++i) {
        const std::string& t = tok[i];
        LSF_CHECK(!t.empty(), "PA-AUG '%s': empty token %zu", s.c_str(), i);
        std::string m;
        for (const char* name : methods)
            if (t.rfind(name, 0) == 0) m = name;
        LSF_CHECK(!m.empty(), "PA-AUG '%s': unknown token '%s' (known: dropout, swap, mix, sparse, noise, jitter, "
                  "distance, each optionally followed by pXY)", s.c_str(), t.c_str());
        LSF_CHECK(m != "random", "PA-AUG '%s': random partitions are not supported", s.c_str());
        LSF_CHECK(std::find(seen.begin(), seen.end(), m) == seen.end(), "PA-AUG '%s': '%s' appears twice", s.c_str(),
                  m.c_str());
        seen.push_back(m);
        const std::string num = t.substr(m.size());
        LSF_CHECK(num.empty() || (all_digits(num) && num.size() <= 6), "PA-AUG '%s': token '%s': expected %s followed "
                  "by digits", s.c_str(), t.c_str(), m.c_str());
        double p = 1.0;
        if (m != "distance" && i + 1 < tok.size() && !tok[i + 1].empty() && tok[i + 1][0] == 'p') {
            const std::string d = tok[++i].substr(1);
            LSF_CHECK(all_digits(d) && (d.size() == 2 || d.size() == 3), "PA-AUG '%s': probability '%s' must be pXY "
                      "(X.Y) or pXYZ (X.YZ)", s.c_str(), tok[i].c_str());
            p = std::stod(d) / (d.size() == 2 ? 10.0 : 100.0);
            LSF_CHECK(p <= 1.0, "PA-AUG '%s': probability '%s' is above 1", s.c_str(), tok[i].c_str());
        }
        if (m == "jitter") {
            c.jitter_sigma = num.empty() ? 0.1 : std::stod(num) / std::pow(10.0, double(num.size() - 1));
            c.jitter_p = p;
            continue;
        }
        const int k = num.empty() ? 1 : std::stoi(num);
        if (m == "dropout") c.dropout_parts = k, c.dropout_p = k > 0 ? p : 0;
        if (m == "sparse") c.sparse_points = k, c.sparse_p = p;
        if (m == "noise") c.noise_points = k, c.noise_p = k > 0 ? p : 0;
        if (m == "distance") c.max_x = k;
        if (m == "swap" || m == "mix") {
            LSF_CHECK(k <= 1, "PA-AUG '%s': %s of %d parts per box is not supported (1)", s.c_str(), m.c_str(), k);
            (m == "swap" ? c.swap_p : c.mix_p) = k > 0 ? p : 0;
        }
    }
    return c;
}

}  // namespace lsf::augment
