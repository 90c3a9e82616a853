// GT database construction, file format and the paste step (gt_sampling.h).
// File layout (little-endian): "LSFGTDB1", int32 dim, int64 count, then per entry:
//   int32 name_len, name bytes, int32 id_len, id bytes, 7 x float64 box (x y z l w h yaw),
//   int32 difficulty, int64 n, n*dim float32 points, uint8 has_ring, [n uint8 ring].
#include "lib/augment/gt_sampling.h"

#include <algorithm>
#include <cstring>

#include "lib/core/check.h"
#include "lib/geometry/iou.h"
#include "lib/geometry/transforms.h"
#include "lib/io/io_util.h"

namespace lsf::augment {

int kitti_difficulty(const KittiObject& o) {
    double h = o.bbox[3] - o.bbox[1];
    if (h >= 40 && o.occluded <= 0 && o.truncated <= 0.15) return 0;
    if (h >= 25 && o.occluded <= 1 && o.truncated <= 0.3) return 1;
    if (h >= 25 && o.occluded <= 2 && o.truncated <= 0.5) return 2;
    return -1;
}

GtDatabase build_gt_database(const KittiDataset& ds) {
    GtDatabase db;
    db.dim = ds.options().num_point_features;
    for (int64_t i = 0; i < ds.size(); ++i) {
        KittiFrame fr = ds.load(i);
        const PointCloud& pc = fr.points;
        std::vector<int32_t> owner = points_in_boxes(pc.data.data(), size_t(pc.size()), size_t(pc.dim), fr.boxes);
        std::vector<GtEntry> es(fr.boxes.size());
        for (size_t j = 0; j < fr.boxes.size(); ++j) {
            es[j].name = fr.objects[j].type;
            es[j].frame_id = fr.id;
            es[j].box = fr.boxes[j];
            es[j].difficulty = kitti_difficulty(fr.objects[j]);
        }
        for (int64_t k = 0; k < pc.size(); ++k) {
            int32_t j = owner[size_t(k)];
            if (j < 0) continue;
            const float* p = pc.point(k);
            GtEntry& e = es[size_t(j)];
            const Box3D& b = fr.boxes[size_t(j)];
            e.points.push_back(float(p[0] - b.x));
            e.points.push_back(float(p[1] - b.y));
            e.points.push_back(float(p[2] - b.z));
            for (int c = 3; c < pc.dim; ++c) e.points.push_back(p[c]);
            if (pc.has_ring()) e.ring.push_back(pc.ring[size_t(k)]);
        }
        for (GtEntry& e : es)
            if (e.name != "DontCare") db.entries.push_back(std::move(e));
    }
    return db;
}

namespace {
template <class T>
void put(std::string* s, const T& v) {
    s->append(reinterpret_cast<const char*>(&v), sizeof(T));
}
void put_str(std::string* s, const std::string& v) {
    put(s, int32_t(v.size()));
    s->append(v);
}

struct Reader {
    const std::vector<uint8_t>& b;
    const std::string& path;
    size_t off = 0;
    void need(size_t n) {
        LSF_CHECK(off + n <= b.size(), "%s: truncated GT database at byte %zu (needs %zu more bytes)", path.c_str(),
                  off, n);
    }
    template <class T>
    T get() {
        need(sizeof(T));
        T v;
        std::memcpy(&v, b.data() + off, sizeof(T));
        off += sizeof(T);
        return v;
    }
    std::string get_str() {
        int32_t n = get<int32_t>();
        LSF_CHECK(n >= 0 && n < 4096, "%s: bad string length %d at byte %zu", path.c_str(), n, off - 4);
        need(size_t(n));
        std::string s(reinterpret_cast<const char*>(b.data() + off), size_t(n));
        off += size_t(n);
        return s;
    }
};
}  // namespace

void save_gt_database(const std::string& path, const GtDatabase& db) {
    std::string s = "LSFGTDB1";
    put(&s, int32_t(db.dim));
    put(&s, int64_t(db.entries.size()));
    for (const GtEntry& e : db.entries) {
        put_str(&s, e.name);
        put_str(&s, e.frame_id);
        for (double v : {e.box.x, e.box.y, e.box.z, e.box.l, e.box.w, e.box.h, e.box.yaw}) put(&s, v);
        put(&s, int32_t(e.difficulty));
        int64_t n = e.num_points(db.dim);
        put(&s, n);
        if (!e.points.empty())  // objects may hold no point
            s.append(reinterpret_cast<const char*>(e.points.data()), e.points.size() * sizeof(float));
        put(&s, uint8_t(e.ring.empty() ? 0 : 1));
        if (!e.ring.empty()) s.append(reinterpret_cast<const char*>(e.ring.data()), e.ring.size());
    }
    write_file_atomic(path, s);
}

GtDatabase load_gt_database(const std::string& path) {
    std::vector<uint8_t> bytes = read_file_bytes(path);
    Reader r{bytes, path};
    r.need(8);
    LSF_CHECK(std::memcmp(bytes.data(), "LSFGTDB1", 8) == 0, "%s: not an lsf GT database (bad magic at byte 0)",
              path.c_str());
    r.off = 8;
    GtDatabase db;
    db.dim = r.get<int32_t>();
    LSF_CHECK(db.dim >= 3 && db.dim <= 16, "%s: bad point dimension %d at byte 8", path.c_str(), db.dim);
    int64_t count = r.get<int64_t>();
    LSF_CHECK(count >= 0 && count < (int64_t(1) << 32), "%s: bad entry count %lld at byte 12", path.c_str(),
              (long long)count);
    for (int64_t k = 0; k < count; ++k) {
        GtEntry e;
        e.name = r.get_str();
        e.frame_id = r.get_str();
        double v[7];
        for (double& x : v) x = r.get<double>();
        e.box = Box3D{v[0], v[1], v[2], v[3], v[4], v[5], v[6]};
        e.difficulty = r.get<int32_t>();
        int64_t n = r.get<int64_t>();
        LSF_CHECK(n >= 0 && n < (int64_t(1) << 28), "%s: bad point count %lld at byte %zu", path.c_str(), (long long)n,
                  r.off - 8);
        size_t nb = size_t(n) * size_t(db.dim) * sizeof(float);
        r.need(nb);
        e.points.resize(size_t(n) * size_t(db.dim));
        if (nb > 0) std::memcpy(e.points.data(), bytes.data() + r.off, nb);  // objects may hold no point
        r.off += nb;
        if (r.get<uint8_t>()) {
            r.need(size_t(n));
            e.ring.assign(bytes.begin() + long(r.off), bytes.begin() + long(r.off + size_t(n)));
            r.off += size_t(n);
        }
        db.entries.push_back(std::move(e));
    }
    LSF_CHECK(r.off == bytes.size(), "%s: %zu trailing bytes after the last entry (byte %zu)", path.c_str(),
              bytes.size() - r.off, r.off);
    return db;
}

// Scene points inside b above its bottom slab (collisions), and the indices of all inside.
static int collision_points(const PointCloud& pc, const Box3D& b, double slab) {
    int c = 0;
    for (int64_t i = 0; i < pc.size(); ++i) {
        const float* p = pc.point(i);
        if (p[2] > b.z - b.h / 2 + slab && point_in_box(b, p[0], p[1], p[2])) ++c;
    }
    return c;
}

// Height of the ground under box b: 20th percentile of the scene points' z inside its footprint
// grown by 0.3 m. False with fewer than 3 such points.
static bool ground_under(const PointCloud& pc, const Box3D& b, double* z) {
    Box3D col = b;
    col.l += 0.6;
    col.w += 0.6;
    col.h = 1e6;
    std::vector<float> zs;
    for (int64_t i = 0; i < pc.size(); ++i)
        if (point_in_box(col, pc.point(i)[0], pc.point(i)[1], b.z)) zs.push_back(pc.point(i)[2]);
    if (zs.size() < 3) return false;
    size_t k = zs.size() / 5;
    std::nth_element(zs.begin(), zs.begin() + long(k), zs.end());
    *z = zs[k];
    return true;
}

int gt_sample(const GtDatabase& db, const GtSamplingConfig& cfg, Rng& rng, AugFrame* f) {
    LSF_CHECK(db.dim == f->points.dim, "gt sampling: database has %d floats per point, the frame %d", db.dim,
              f->points.dim);
    std::vector<size_t> pasted;
    std::vector<Box3D> pasted_box;  // the entries' boxes, moved onto the ground
    std::vector<Box3D> taken = f->boxes;
    for (const auto& [name, target] : cfg.sample_groups) {
        int existing = int(std::count(f->names.begin(), f->names.end(), name));
        int want = cfg.limit_whole_scene ? target - existing : target;
        if (want <= 0) continue;
        auto mp = cfg.min_points.find(name);
        int min_pts = mp == cfg.min_points.end() ? 0 : mp->second;
        std::vector<size_t> pool;
        for (size_t k = 0; k < db.entries.size(); ++k) {
            const GtEntry& e = db.entries[k];
            if (e.name == name && e.num_points(db.dim) >= min_pts && !(cfg.skip_no_difficulty && e.difficulty < 0))
                pool.push_back(k);
        }
        // Partial Fisher-Yates: `want` distinct candidates in random order.
        for (int c = 0; c < want && size_t(c) < pool.size(); ++c) {
            size_t pick = size_t(c) + size_t(rng.below(uint64_t(pool.size() - size_t(c))));
            std::swap(pool[size_t(c)], pool[pick]);
            const GtEntry& e = db.entries[pool[size_t(c)]];
            Box3D box = e.box;
            double g;
            if (cfg.place_on_ground && ground_under(f->points, box, &g)) box.z = g + box.h / 2;
            bool free = true;
            for (const Box3D& t : taken)
                if (iou_bev(box, t) > 0) {
                    free = false;
                    break;
                }
            if (!free || collision_points(f->points, box, cfg.bottom_slab) > cfg.max_collision_points) continue;
            taken.push_back(box);
            pasted.push_back(pool[size_t(c)]);
            pasted_box.push_back(box);
        }
    }
    if (pasted.empty()) return 0;
    PointCloud& pc = f->points;
    std::vector<uint8_t> keep(size_t(pc.size()), 1);
    for (int64_t i = 0; i < pc.size(); ++i)
        for (const Box3D& b : pasted_box) {
            if (point_in_box(b, pc.point(i)[0], pc.point(i)[1], pc.point(i)[2])) {
                keep[size_t(i)] = 0;
                break;
            }
        }
    filter_points(&pc, keep);
    bool ring = pc.has_ring() || pc.size() == 0;
    for (size_t k : pasted) ring = ring && !db.entries[k].ring.empty();
    if (!ring) pc.ring.clear();
    for (size_t k = 0; k < pasted.size(); ++k) {
        const GtEntry& e = db.entries[pasted[k]];
        const Box3D& b = pasted_box[k];
        int64_t n = e.num_points(db.dim);
        for (int64_t i = 0; i < n; ++i) {
            const float* p = e.points.data() + size_t(i) * size_t(db.dim);
            pc.data.push_back(float(p[0] + b.x));
            pc.data.push_back(float(p[1] + b.y));
            pc.data.push_back(float(p[2] + b.z));
            for (int c = 3; c < db.dim; ++c) pc.data.push_back(p[c]);
        }
        if (ring) pc.ring.insert(pc.ring.end(), e.ring.begin(), e.ring.end());
        f->boxes.push_back(b);
        f->names.push_back(e.name);
    }
    return int(pasted.size());
}

}  // namespace lsf::augment
