// Raw float32 point files (KITTI .bin, nuScenes .pcd.bin, N x dim) and the format dispatch.
// PCD and PLY live in pcd.cpp and ply.cpp. Little-endian hosts only (checked at compile time).
#include "lib/io/point_cloud.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "lib/core/check.h"
#include "lib/io/io_util.h"

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "lsf3d file formats assume a little-endian host");

namespace lsf {

static bool ends_with(const std::string& s, const std::string& suf) {
    return s.size() >= suf.size() && s.compare(s.size() - suf.size(), suf.size(), suf) == 0;
}

void keep_points(PointCloud& pc, const std::vector<char>& keep) {
    LSF_CHECK(int64_t(keep.size()) == pc.size(), "keep_points: %zu flags for %lld points", keep.size(),
              (long long)pc.size());
    int64_t n = pc.size(), m = 0;
    for (int64_t i = 0; i < n; ++i) {
        if (!keep[size_t(i)]) continue;
        if (m != i) {
            std::copy(pc.point(i), pc.point(i) + pc.dim, pc.point(m));
            if (pc.has_ring()) pc.ring[size_t(m)] = pc.ring[size_t(i)];
        }
        ++m;
    }
    pc.data.resize(size_t(m) * size_t(pc.dim));
    if (pc.has_ring()) pc.ring.resize(size_t(m));
}

PointFormat point_format_from_name(const std::string& name) {
    if (name == "auto") return PointFormat::Auto;
    if (name == "kitti") return PointFormat::KittiBin;
    if (name == "nuscenes") return PointFormat::NuscenesBin;
    if (name == "bin") return PointFormat::RawBin;
    if (name == "pcd") return PointFormat::Pcd;
    if (name == "ply") return PointFormat::Ply;
    LSF_FAIL("unknown point format '%s' (auto, kitti, nuscenes, bin, pcd, ply)", name.c_str());
}

PointFormat point_format_for_path(const std::string& path) {
    if (ends_with(path, ".pcd.bin")) return PointFormat::NuscenesBin;
    if (ends_with(path, ".pcd")) return PointFormat::Pcd;
    if (ends_with(path, ".ply")) return PointFormat::Ply;
    if (ends_with(path, ".bin")) return PointFormat::KittiBin;
    LSF_FAIL("%s: cannot tell the point format from the extension (.bin, .pcd.bin, .pcd, .ply); "
             "give it explicitly", path.c_str());
}

PointCloud parse_points_bin(const uint8_t* bytes, size_t n, int dim, const std::string& name) {
    LSF_CHECK(dim >= 3 && dim <= 64, "%s: point dimension %d out of range 3..64", name.c_str(), dim);
    size_t rec = size_t(dim) * 4;
    LSF_CHECK(n > 0, "%s: empty point file", name.c_str());
    LSF_CHECK(n % rec == 0, "%s: size %zu bytes is not a multiple of the point size %zu (%d float32); "
              "truncated after byte %zu", name.c_str(), n, rec, dim, n - n % rec);
    PointCloud pc;
    pc.dim = dim;
    pc.data.resize(n / 4);
    std::memcpy(pc.data.data(), bytes, n);
    for (size_t k = 0; k < pc.data.size(); ++k) {
        LSF_CHECK(std::isfinite(pc.data[k]), "%s: non-finite value at byte offset %zu (point %zu, column %zu)",
                  name.c_str(), k * 4, k / size_t(dim), k % size_t(dim));
    }
    return pc;
}

PointCloud read_points_bin(const std::string& path, int dim) {
    std::vector<uint8_t> b = read_file_bytes(path);
    return parse_points_bin(b.data(), b.size(), dim, path);
}

void write_points_bin(const std::string& path, const PointCloud& pc) {
    LSF_CHECK(pc.dim >= 3 && int64_t(pc.data.size()) == pc.size() * pc.dim, "%s: malformed PointCloud "
              "(dim %d, %zu floats)", path.c_str(), pc.dim, pc.data.size());
    write_file_atomic(path, pc.data.data(), pc.data.size() * sizeof(float));
}

PointCloud read_nuscenes_bin(const std::string& path) {
    std::vector<uint8_t> b = read_file_bytes(path);
    return parse_nuscenes_bin(b.data(), b.size(), path);
}

PointCloud parse_nuscenes_bin(const uint8_t* bytes, size_t nbytes, const std::string& path) {
    PointCloud raw = parse_points_bin(bytes, nbytes, 5, path);
    int64_t n = raw.size();
    PointCloud pc;
    pc.dim = 4;
    pc.data.resize(size_t(n) * 4);
    pc.ring.resize(size_t(n));
    for (int64_t i = 0; i < n; ++i) {
        const float* p = raw.point(i);
        std::memcpy(pc.point(i), p, 4 * sizeof(float));
        float r = p[4];
        LSF_CHECK(r >= 0 && r <= 255 && r == std::floor(r), "%s: ring %g of point %lld (byte offset %lld) is not "
                  "an integer 0..255", path.c_str(), double(r), (long long)i, (long long)(i * 20 + 16));
        pc.ring[size_t(i)] = uint8_t(r);
    }
    return pc;
}

void write_nuscenes_bin(const std::string& path, const PointCloud& pc) {
    int64_t n = pc.size();
    LSF_CHECK(pc.dim == 4, "%s: nuScenes writer needs dim 4 + ring, got dim %d", path.c_str(), pc.dim);
    LSF_CHECK(int64_t(pc.ring.size()) == n, "%s: nuScenes writer needs a ring per point (%zu rings, %lld points)",
              path.c_str(), pc.ring.size(), (long long)n);
    std::vector<float> out(size_t(n) * 5);
    for (int64_t i = 0; i < n; ++i) {
        std::memcpy(&out[size_t(i) * 5], pc.point(i), 4 * sizeof(float));
        out[size_t(i) * 5 + 4] = float(pc.ring[size_t(i)]);
    }
    write_file_atomic(path, out.data(), out.size() * sizeof(float));
}

PointCloud read_point_cloud(const std::string& path, PointFormat fmt, int dim) {
    if (fmt == PointFormat::Auto) fmt = point_format_for_path(path);
    switch (fmt) {
        case PointFormat::KittiBin:
            LSF_CHECK(dim == 0 || dim == 4, "%s: KITTI .bin has 4 floats per point, not %d (use format bin)",
                      path.c_str(), dim);
            return read_points_bin(path, 4);
        case PointFormat::NuscenesBin:
            LSF_CHECK(dim == 0 || dim == 5, "%s: nuScenes .pcd.bin has 5 floats per point, not %d", path.c_str(),
                      dim);
            return read_nuscenes_bin(path);
        case PointFormat::RawBin:
            LSF_CHECK(dim > 0, "%s: raw .bin needs the point dimension (--dim)", path.c_str());
            return read_points_bin(path, dim);
        case PointFormat::Pcd: return read_pcd(path);
        case PointFormat::Ply: return read_ply(path);
        case PointFormat::Auto: break;
    }
    LSF_FAIL("%s: unreachable point format", path.c_str());
}

void write_point_cloud(const std::string& path, const PointCloud& pc, PointFormat fmt) {
    if (fmt == PointFormat::Auto) fmt = point_format_for_path(path);
    switch (fmt) {
        case PointFormat::KittiBin:
            LSF_CHECK(pc.dim == 4, "%s: KITTI .bin needs dim 4, got %d", path.c_str(), pc.dim);
            return write_points_bin(path, pc);
        case PointFormat::RawBin: return write_points_bin(path, pc);
        case PointFormat::NuscenesBin: return write_nuscenes_bin(path, pc);
        case PointFormat::Pcd: return write_pcd(path, pc, true);
        case PointFormat::Ply: return write_ply(path, pc, true);
        case PointFormat::Auto: break;
    }
    LSF_FAIL("%s: unreachable point format", path.c_str());
}

}  // namespace lsf
