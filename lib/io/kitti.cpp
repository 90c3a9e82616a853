// KITTI velodyne / ring / label / result / calib / ImageSets readers and writers (see kitti.h).
// Label fields follow pcdet/utils/object3d_kitti.py; calib keys calibration_kitti.py.
#include "lib/io/kitti.h"

#include <cmath>
#include <cstdio>
#include <set>

#include "lib/core/check.h"
#include "lib/io/io_util.h"

namespace lsf {

PointCloud read_kitti_velodyne(const std::string& path) { return read_points_bin(path, 4); }

void write_kitti_velodyne(const std::string& path, const PointCloud& pc) {
    LSF_CHECK(pc.dim == 4, "%s: KITTI velodyne needs 4 floats per point, got %d", path.c_str(), pc.dim);
    write_points_bin(path, pc);
}

std::vector<uint8_t> read_kitti_ring(const std::string& path, int64_t expected_points) {
    std::vector<uint8_t> r = read_file_bytes(path);
    LSF_CHECK(!r.empty(), "%s: empty ring file", path.c_str());
    LSF_CHECK(expected_points < 0 || int64_t(r.size()) == expected_points,
              "%s: %zu ring bytes but the point cloud has %lld points", path.c_str(), r.size(),
              (long long)expected_points);
    return r;
}

void write_kitti_ring(const std::string& path, const std::vector<uint8_t>& ring) {
    write_file_atomic(path, ring.data(), ring.size());
}

bool is_kitti_class(const std::string& t) {
    static const std::set<std::string> names = {"Car",     "Van",  "Truck", "Pedestrian", "Person_sitting",
                                                "Cyclist", "Tram", "Misc",  "DontCare"};
    return names.count(t) > 0;
}

KittiObject parse_kitti_object(const std::string& line, bool with_score, const std::string& where) {
    std::vector<std::string> t = split_blanks(line);
    size_t want = with_score ? 16 : 15;
    LSF_CHECK(t.size() == want || (!with_score && t.size() == 16), "%s: %zu fields, expected %zu%s", where.c_str(),
              t.size(), want, with_score ? " (result line: type + 14 numbers + score)" : " (or 16 with a score)");
    KittiObject o;
    o.type = t[0];
    LSF_CHECK(is_kitti_class(o.type), "%s: unknown class '%s'", where.c_str(), o.type.c_str());
    double v[15];
    static const char* names[15] = {"truncated", "occluded", "alpha", "bbox left", "bbox top", "bbox right",
                                    "bbox bottom", "h", "w", "l", "x", "y", "z", "rotation_y", "score"};
    for (size_t i = 1; i < t.size(); ++i) {
        LSF_CHECK(parse_double(t[i], &v[i - 1]) && std::isfinite(v[i - 1]), "%s: field %zu (%s) is not a finite "
                  "number: '%s'", where.c_str(), i + 1, names[i - 1], t[i].c_str());
    }
    LSF_CHECK(v[1] == std::floor(v[1]) && v[1] >= -1 && v[1] <= 3, "%s: occluded must be an integer -1..3, got '%s'",
              where.c_str(), t[2].c_str());
    o.truncated = v[0];
    o.occluded = int(v[1]);
    o.alpha = v[2];
    for (int k = 0; k < 4; ++k) o.bbox[size_t(k)] = v[3 + k];
    o.box.h = v[7];
    o.box.w = v[8];
    o.box.l = v[9];
    o.box.x = v[10];
    o.box.y = v[11];
    o.box.z = v[12];
    o.box.ry = v[13];
    o.has_score = t.size() == 16;
    o.score = o.has_score ? v[14] : 0.0;
    return o;
}

std::vector<KittiObject> parse_kitti_objects(const std::string& text, bool result, const std::string& name) {
    std::vector<KittiObject> out;
    const std::vector<std::string> lines = split_lines(text);
    for (size_t i = 0; i < lines.size(); ++i) {
        if (split_blanks(lines[i]).empty()) continue;
        out.push_back(parse_kitti_object(lines[i], result, name + ":" + std::to_string(i + 1)));
    }
    return out;
}

std::vector<KittiObject> read_kitti_label(const std::string& path) {
    return parse_kitti_objects(read_file_text(path), false, path);
}

std::vector<KittiObject> read_kitti_result(const std::string& path) {
    return parse_kitti_objects(read_file_text(path), true, path);
}

static std::string fmt_num(double v, int precision) {
    if (precision < 0) return format_double_exact(v);
    return strprintf("%.*f", precision, v);
}

std::string format_kitti_object(const KittiObject& o, bool with_score, int precision) {
    LSF_CHECK(!o.type.empty() && o.type.find_first_of(" \t\r\n") == std::string::npos, "bad object type '%s'",
              o.type.c_str());
    std::string s = o.type + " " + fmt_num(o.truncated, precision) + " " + std::to_string(o.occluded);
    const double v[12] = {o.alpha, o.bbox[0], o.bbox[1], o.bbox[2], o.bbox[3], o.box.h,
                          o.box.w, o.box.l,   o.box.x,   o.box.y,   o.box.z,   o.box.ry};
    for (double x : v) s += " " + fmt_num(x, precision);
    if (with_score) s += " " + fmt_num(o.score, precision);
    return s;
}

static void write_objects(const std::string& path, const std::vector<KittiObject>& objs, bool score, int precision) {
    std::string s;
    for (const KittiObject& o : objs) s += format_kitti_object(o, score, precision) + "\n";
    write_file_atomic(path, s);
}

void write_kitti_label(const std::string& path, const std::vector<KittiObject>& objs, int precision) {
    bool score = !objs.empty() && objs[0].has_score;
    for (const KittiObject& o : objs)
        LSF_CHECK(o.has_score == score, "%s: some objects have a score and some do not", path.c_str());
    write_objects(path, objs, score, precision);
}

void write_kitti_result(const std::string& path, const std::vector<KittiObject>& objs, int precision) {
    write_objects(path, objs, true, precision);
}

// ---- calib ----

Calib KittiCalibFile::calib() const {
    Calib c;
    c.P2 = P2;
    c.R0_rect = R0_rect;
    c.Tr_velo_to_cam = Tr_velo_to_cam;
    return c;
}

// The 3x3 block (row stride `stride`) must be invertible: |det| / (product of the row norms), 1
// for a rotation and 0.7 for KITTI's P2, must exceed 1e-6. A singular R0_rect or Tr_velo_to_cam
// cannot map a camera box back to the LiDAR frame; a singular P2 projects everything to one line.
static void check_invertible(const double* m, int stride, const char* key, const std::string& name) {
    const double* r0 = m;
    const double* r1 = m + stride;
    const double* r2 = m + 2 * stride;
    const double det = r0[0] * (r1[1] * r2[2] - r1[2] * r2[1]) - r0[1] * (r1[0] * r2[2] - r1[2] * r2[0]) +
                       r0[2] * (r1[0] * r2[1] - r1[1] * r2[0]);
    auto norm = [](const double* r) { return std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]); };
    const double scale = norm(r0) * norm(r1) * norm(r2);
    LSF_CHECK(scale > 0 && std::isfinite(det) && std::fabs(det) > 1e-6 * scale,
              "%s: %s is singular (its 3x3 part has determinant %g): not a usable calibration", name.c_str(), key, det);
}

KittiCalibFile parse_kitti_calib(const std::string& text, const std::string& name) {
    KittiCalibFile c;
    std::set<std::string> seen;
    const std::vector<std::string> lines = split_lines(text);
    for (size_t li = 0; li < lines.size(); ++li) {
        const int line_no = int(li) + 1;
        std::vector<std::string> t = split_blanks(lines[li]);
        if (t.empty()) continue;
        std::string key = t[0];
        LSF_CHECK(key.size() > 1 && key.back() == ':', "%s:%d: expected 'KEY: values', got '%s'", name.c_str(),
                  line_no, key.c_str());
        key.pop_back();
        if (key == "R_rect") key = "R0_rect";
        if (key == "Tr_velo_cam") key = "Tr_velo_to_cam";
        if (key == "Tr_imu_velo") key = "Tr_imu_to_velo";
        double* dst = nullptr;
        size_t want = 12;
        if (key == "P0") { dst = c.P0.data(); c.has_P0 = true; }
        else if (key == "P1") { dst = c.P1.data(); c.has_P1 = true; }
        else if (key == "P2") dst = c.P2.data();
        else if (key == "P3") { dst = c.P3.data(); c.has_P3 = true; }
        else if (key == "R0_rect") { dst = c.R0_rect.data(); want = 9; }
        else if (key == "Tr_velo_to_cam") dst = c.Tr_velo_to_cam.data();
        else if (key == "Tr_imu_to_velo") { dst = c.Tr_imu_to_velo.data(); c.has_Tr_imu_to_velo = true; }
        else LSF_FAIL("%s:%d: unknown calibration key '%s'", name.c_str(), line_no, key.c_str());
        LSF_CHECK(seen.insert(key).second, "%s:%d: %s given twice", name.c_str(), line_no, key.c_str());
        LSF_CHECK(t.size() - 1 == want, "%s:%d: %s has %zu numbers, expected %zu", name.c_str(), line_no, key.c_str(),
                  t.size() - 1, want);
        for (size_t i = 0; i < want; ++i)
            LSF_CHECK(parse_double(t[i + 1], &dst[i]) && std::isfinite(dst[i]), "%s:%d: %s value %zu is not a finite "
                      "number: '%s'", name.c_str(), line_no, key.c_str(), i + 1, t[i + 1].c_str());
    }
    for (const char* req : {"P2", "R0_rect", "Tr_velo_to_cam"})
        LSF_CHECK(seen.count(req), "%s: missing %s", name.c_str(), req);
    check_invertible(c.R0_rect.data(), 3, "R0_rect", name);
    check_invertible(c.Tr_velo_to_cam.data(), 4, "Tr_velo_to_cam", name);
    check_invertible(c.P2.data(), 4, "P2", name);
    return c;
}

KittiCalibFile read_kitti_calib_file(const std::string& path) { return parse_kitti_calib(read_file_text(path), path); }
Calib read_kitti_calib(const std::string& path) { return read_kitti_calib_file(path).calib(); }

void write_kitti_calib(const std::string& path, const KittiCalibFile& c) {
    auto line = [](const char* key, const double* v, size_t n) {
        std::string s = key;
        for (size_t i = 0; i < n; ++i) s += " " + format_double_exact(v[i]);
        return s + "\n";
    };
    static const double imu_id[12] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0};
    std::string s;
    s += line("P0:", (c.has_P0 ? c.P0 : c.P2).data(), 12);
    s += line("P1:", (c.has_P1 ? c.P1 : c.P2).data(), 12);
    s += line("P2:", c.P2.data(), 12);
    s += line("P3:", (c.has_P3 ? c.P3 : c.P2).data(), 12);
    s += line("R0_rect:", c.R0_rect.data(), 9);
    s += line("Tr_velo_to_cam:", c.Tr_velo_to_cam.data(), 12);
    s += line("Tr_imu_to_velo:", c.has_Tr_imu_to_velo ? c.Tr_imu_to_velo.data() : imu_id, 12);
    write_file_atomic(path, s);
}

void write_kitti_calib(const std::string& path, const Calib& c) {
    KittiCalibFile f;
    f.P2 = c.P2;
    f.R0_rect = c.R0_rect;
    f.Tr_velo_to_cam = c.Tr_velo_to_cam;
    write_kitti_calib(path, f);
}

// ---- ImageSets ----

std::vector<std::string> parse_image_set(const std::string& text, const std::string& name) {
    std::vector<std::string> ids;
    std::set<std::string> seen;
    const std::vector<std::string> lines = split_lines(text);
    for (size_t li = 0; li < lines.size(); ++li) {
        const int line_no = int(li) + 1;
        std::vector<std::string> t = split_blanks(lines[li]);
        if (t.empty()) continue;
        LSF_CHECK(t.size() == 1, "%s:%d: expected one frame id per line", name.c_str(), line_no);
        for (char ch : t[0])
            LSF_CHECK(std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-', "%s:%d: bad frame id '%s'",
                      name.c_str(), line_no, t[0].c_str());
        LSF_CHECK(seen.insert(t[0]).second, "%s:%d: frame id %s listed twice", name.c_str(), line_no, t[0].c_str());
        ids.push_back(t[0]);
    }
    return ids;
}

std::vector<std::string> read_image_set(const std::string& path) { return parse_image_set(read_file_text(path), path); }

void write_image_set(const std::string& path, const std::vector<std::string>& ids) {
    std::string s;
    for (const std::string& id : ids) s += id + "\n";
    write_file_atomic(path, s);
}

std::string kitti_frame_id(int64_t index) {
    LSF_CHECK(index >= 0, "negative frame index %lld", (long long)index);
    return strprintf("%06lld", (long long)index);
}

}  // namespace lsf
