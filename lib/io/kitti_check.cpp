// check_kitti_dataset (see kitti_check.h): walks the frames of a KITTI root and records every
// problem instead of stopping at the first, so one run lists all broken files.
#include "lib/io/kitti_check.h"

#include <cmath>
#include <cstring>
#include <filesystem>

#include "lib/core/check.h"
#include "lib/geometry/transforms.h"
#include "lib/io/io_util.h"
#include "lib/io/kitti.h"
#include "lib/io/kitti_dataset.h"

namespace lsf {

namespace fs = std::filesystem;

std::string CheckIssue::str() const {
    std::string s = error ? "error: " : "warning: ";
    s += file;
    if (!location.empty()) s += ": " + location;
    return s + ": " + message;
}

namespace {

struct Checker {
    KittiCheckReport& rep;
    const KittiCheckOptions& opts;

    void add(bool error, const std::string& file, const std::string& loc, const std::string& msg) {
        rep.issues.push_back({error, file, loc, msg});
        (error ? rep.errors : rep.warnings) += 1;
    }
    // Turns a reader's lsf::Error ("FILE:LINE: msg [src:line]") into an issue.
    void add_exception(const std::string& file, const std::string& what) {
        std::string m = what;
        if (size_t b = m.rfind(" ["); b != std::string::npos && m.back() == ']') m.resize(b);
        std::string loc;
        if (m.rfind(file + ":", 0) == 0) {
            m = m.substr(file.size() + 1);
            size_t k = 0;
            while (k < m.size() && std::isdigit(static_cast<unsigned char>(m[k]))) ++k;
            if (k > 0 && k < m.size() && m[k] == ':') {
                loc = "line " + m.substr(0, k);
                m = m.substr(k + 1);
            }
            while (!m.empty() && m[0] == ' ') m.erase(0, 1);
        }
        add(true, file, loc, m);
    }

    // Returns the points when the file is valid (else records why and returns dim 0).
    PointCloud check_points(const std::string& path) {
        PointCloud pc;
        pc.dim = 0;
        if (!file_exists(path)) {
            add(true, path, "", "missing point file");
            return pc;
        }
        std::vector<uint8_t> b;
        try {
            b = read_file_bytes(path);
        } catch (const Error& e) {
            add_exception(path, e.what());
            return pc;
        }
        size_t rec = size_t(opts.num_point_features) * 4;
        if (b.empty()) {
            add(true, path, "", "empty point file");
            return pc;
        }
        if (b.size() % rec)
            add(true, path, strprintf("byte offset %zu", b.size() - b.size() % rec),
                strprintf("size %zu bytes is not a multiple of the point size %zu: truncated last point", b.size(), rec));
        size_t nf = b.size() / rec * size_t(opts.num_point_features), bad = 0, first = 0;
        const uint8_t* p = b.data();
        for (size_t k = 0; k < nf; ++k) {
            float v;
            std::memcpy(&v, p + 4 * k, 4);
            if (!std::isfinite(v) && bad++ == 0) first = k;
        }
        if (bad)
            add(true, path, strprintf("byte offset %zu", first * 4),
                strprintf("%zu non-finite values (NaN/Inf), first in point %zu", bad,
                          first / size_t(opts.num_point_features)));
        if (bad || b.size() % rec) return pc;
        pc = parse_points_bin(b.data(), b.size(), opts.num_point_features, path);
        rep.points += pc.size();
        const LimitViolations v = find_out_of_limits(pc, opts.point_limits);
        if (v.any())
            add(true, path, strprintf("byte offset %lld", (long long)(v.first_point * pc.dim + v.first_column) * 4),
                v.str(opts.point_limits));
        return pc;
    }

    struct LabelBox { int line; std::string type; CameraBox box; };

    std::vector<LabelBox> check_labels(const std::string& path) {
        std::vector<LabelBox> boxes;
        if (!file_exists(path)) {
            add(true, path, "", "missing label file");
            return boxes;
        }
        std::string text;
        try {
            text = read_file_text(path);
        } catch (const Error& e) {
            add_exception(path, e.what());
            return boxes;
        }
        const std::vector<std::string> lines = split_lines(text);
        for (size_t i = 0; i < lines.size(); ++i) {
            const std::string& line = lines[i];
            const int line_no = int(i) + 1;
            if (split_blanks(line).empty()) continue;
            std::string loc = "line " + std::to_string(line_no);
            try {
                KittiObject o = parse_kitti_object(line, false, path + ":" + std::to_string(line_no));
                rep.objects[o.type] += 1;
                if (o.type == "DontCare") continue;
                if (!(o.box.h > 0 && o.box.w > 0 && o.box.l > 0)) {
                    add(true, path, loc, strprintf("%s box has non-positive dimensions h %g w %g l %g", o.type.c_str(),
                                                   o.box.h, o.box.w, o.box.l));
                    continue;
                }
                boxes.push_back({line_no, o.type, o.box});
            } catch (const Error& err) {
                add_exception(path, err.what());
            }
        }
        return boxes;
    }

    bool check_calib(const std::string& path, Calib* out) {
        if (!file_exists(path)) {
            add(true, path, "", "missing calib file");
            return false;
        }
        try {
            *out = read_kitti_calib(path);
        } catch (const Error& e) {
            add_exception(path, e.what());
            return false;
        }
        return true;
    }

    void check_frame(const std::string& base, const std::string& id) {
        rep.frames += 1;
        PointCloud pc = check_points(base + "/" + opts.velodyne_dir + "/" + id + ".bin");
        std::string ring = base + "/ring/" + id + ".bin";
        if (pc.dim > 0 && file_exists(ring)) {
            int64_t n = file_size(ring);
            if (n != pc.size())
                add(true, ring, "", strprintf("%lld ring bytes but the point file has %lld points", (long long)n,
                                              (long long)pc.size()));
        }
        Calib calib;
        bool calib_ok = check_calib(base + "/calib/" + id + ".txt", &calib);
        if (opts.subset == "testing") return;
        std::string label = base + "/label_2/" + id + ".txt";
        std::vector<LabelBox> boxes = check_labels(label);
        if (!opts.check_box_points || pc.dim == 0 || !calib_ok) return;
        for (const LabelBox& lb : boxes) {
            Box3D b = camera_to_lidar(lb.box, calib);
            bool any = false;
            for (int64_t i = 0; i < pc.size() && !any; ++i) {
                const float* p = pc.point(i);
                any = point_in_box(b, p[0], p[1], p[2]);
            }
            if (!any) add(false, label, "line " + std::to_string(lb.line), lb.type + " box contains no LiDAR points");
        }
    }

    // Split files: ids must be well formed (and, with need_points, have a point file).
    std::vector<std::string> split_ids(const std::string& root, const std::string& split, const std::string& vel_dir,
                                       bool need_points) {
        std::string path = root + "/ImageSets/" + split + ".txt";
        std::vector<std::string> ids;
        try {
            ids = read_image_set(path);
        } catch (const Error& e) {
            add_exception(path, e.what());
            return ids;
        }
        for (const std::string& id : ids)
            if (need_points && !file_exists(vel_dir + "/" + id + ".bin"))
                add(true, path, "", "frame " + id + " is listed but has no point file in " + vel_dir);
        return ids;
    }
};

}  // namespace

KittiCheckReport check_kitti_dataset(const std::string& root, const KittiCheckOptions& opts) {
    KittiCheckReport rep;
    Checker c{rep, opts};
    std::string base = root + "/" + opts.subset, vel_dir = base + "/" + opts.velodyne_dir;
    std::error_code ec;
    if (!fs::is_directory(base, ec)) {
        c.add(true, base, "", "not a directory (not a KITTI root?)");
        return rep;
    }
    std::vector<std::string> ids;
    if (!opts.split.empty()) {
        std::string path = root + "/ImageSets/" + opts.split + ".txt";
        if (!file_exists(path)) {
            c.add(true, path, "", "missing split file");
            return rep;
        }
        ids = c.split_ids(root, opts.split, vel_dir, false);  // check_frame reports missing files
    } else {
        if (!fs::is_directory(vel_dir, ec)) {
            c.add(true, vel_dir, "", "missing point-cloud folder");
            return rep;
        }
        ids = list_frame_ids(vel_dir, ".bin");
        if (ids.empty()) c.add(true, vel_dir, "", "no .bin point files");
        if (fs::is_directory(root + "/ImageSets", ec))  // validate the split files present
            for (const char* s : {"train", "val", "trainval", "test"})
                if (file_exists(root + "/ImageSets/" + s + ".txt") && (opts.subset == "testing") == (s == std::string("test")))
                    c.split_ids(root, s, vel_dir, true);
    }
    for (size_t i = 0; i < ids.size(); ++i) {
        try {  // a check that throws records the frame and goes on with the next one
            c.check_frame(base, ids[i]);
        } catch (const Error& e) {
            c.add(true, base, "frame " + ids[i], e.what());
        }
        if (opts.progress) opts.progress(int64_t(i + 1), int64_t(ids.size()));
    }
    return rep;
}

}  // namespace lsf
