// PLY reader and writer (docs/io.md): `format ascii 1.0` or `binary_little_endian 1.0`,
// `element vertex N` first, with x y z and optional intensity / ring properties of any scalar type.
// Elements after the vertices (edges, faces) are ignored by the reader. The writer emits points
// and optional box edges (`element edge`) for MeshLab / CloudCompare.
#include <cstdio>
#include <map>

#include "lib/core/check.h"
#include "lib/geometry/transforms.h"
#include "lib/io/io_util.h"
#include "lib/io/point_cloud.h"
#include "lib/io/scalar_field.h"

namespace lsf {

using detail::PointSink;
using detail::ScalarField;

namespace {

bool ply_type(const std::string& t, char* kind, int* size) {
    static const std::map<std::string, std::pair<char, int>> types = {
        {"char", {'I', 1}},  {"int8", {'I', 1}},    {"uchar", {'U', 1}},   {"uint8", {'U', 1}},
        {"short", {'I', 2}}, {"int16", {'I', 2}},   {"ushort", {'U', 2}},  {"uint16", {'U', 2}},
        {"int", {'I', 4}},   {"int32", {'I', 4}},   {"uint", {'U', 4}},    {"uint32", {'U', 4}},
        {"float", {'F', 4}}, {"float32", {'F', 4}}, {"double", {'F', 8}},  {"float64", {'F', 8}}};
    auto it = types.find(t);
    if (it == types.end()) return false;
    *kind = it->second.first;
    *size = it->second.second;
    return true;
}

struct PlyHeader {
    bool binary = false;
    long long vertices = -1;
    std::map<std::string, ScalarField> bin, txt;  // vertex properties by name
    int rec = 0, tokens = 0;                       // vertex record bytes / ascii tokens
    size_t data_offset = 0;
    int data_line = 0;
};

PlyHeader parse_ply_header(const uint8_t* b, size_t n, const std::string& name) {
    PlyHeader h;
    ByteLines in{b, n};
    const int& line_no = in.line_no;
    std::string element;  // current element
    int n_elements = 0;
    bool done = false, have_format = false;
    while (!done) {
        LSF_CHECK(!in.at_end(), "%s: header ends at line %d without end_header", name.c_str(), line_no);
        std::vector<std::string> t = split_blanks(in.next());
        LSF_CHECK(line_no <= 1000, "%s: no end_header in the first 1000 lines", name.c_str());
        if (line_no == 1) {
            LSF_CHECK(t.size() == 1 && t[0] == "ply", "%s:1: not a PLY file (first line must be 'ply')", name.c_str());
            continue;
        }
        if (t.empty() || t[0] == "comment" || t[0] == "obj_info") continue;
        if (t[0] == "format") {
            LSF_CHECK(t.size() == 3, "%s:%d: bad format line", name.c_str(), line_no);
            if (t[1] == "ascii") h.binary = false;
            else if (t[1] == "binary_little_endian") h.binary = true;
            else LSF_FAIL("%s:%d: unsupported PLY format '%s'", name.c_str(), line_no, t[1].c_str());
            have_format = true;
        } else if (t[0] == "element") {
            long long cnt;
            LSF_CHECK(t.size() == 3 && parse_int(t[2], &cnt) && cnt >= 0 && cnt < (1LL << 40),
                      "%s:%d: bad element line", name.c_str(), line_no);
            element = t[1];
            ++n_elements;
            if (element == "vertex") {
                LSF_CHECK(n_elements == 1, "%s:%d: element vertex must come first", name.c_str(), line_no);
                h.vertices = cnt;
            }
        } else if (t[0] == "property") {
            LSF_CHECK(!element.empty(), "%s:%d: property before any element", name.c_str(), line_no);
            if (element != "vertex") continue;
            LSF_CHECK(t.size() == 3, "%s:%d: vertex properties must be scalars ('property TYPE NAME')",
                      name.c_str(), line_no);
            ScalarField f;
            LSF_CHECK(ply_type(t[1], &f.kind, &f.size), "%s:%d: unknown PLY type '%s'", name.c_str(), line_no,
                      t[1].c_str());
            if (!h.bin.count(t[2])) {
                h.bin[t[2]] = {f.kind, f.size, h.rec};
                h.txt[t[2]] = {f.kind, f.size, h.tokens};
            }
            h.rec += f.size;
            h.tokens += 1;
        } else if (t[0] == "end_header") {
            done = true;
        } else {
            LSF_FAIL("%s:%d: unknown PLY header line '%s'", name.c_str(), line_no, t[0].c_str());
        }
    }
    LSF_CHECK(have_format, "%s: no format line", name.c_str());
    LSF_CHECK(h.vertices >= 0, "%s: no element vertex", name.c_str());
    LSF_CHECK(h.vertices > 0, "%s: empty point cloud (element vertex 0)", name.c_str());
    for (const char* req : {"x", "y", "z"})
        LSF_CHECK(h.bin.count(req), "%s: PLY vertex has no property '%s'", name.c_str(), req);
    h.data_offset = in.pos;
    h.data_line = line_no;
    return h;
}

}  // namespace

PointCloud parse_ply(const uint8_t* b, size_t n, const std::string& name) {
    PlyHeader h = parse_ply_header(b, n, name);
    PointSink sink;
    sink.with_ring = h.bin.count("ring") > 0;
    const char* keys[5] = {"x", "y", "z", "intensity", "ring"};
    const ScalarField* fields[5] = {nullptr, nullptr, nullptr, nullptr, nullptr};  // binary offsets, by key
    for (int k = 0; k < 5; ++k)
        if (auto it = h.bin.find(keys[k]); it != h.bin.end()) fields[k] = &it->second;
    if (h.binary) {
        size_t need = size_t(h.vertices) * size_t(h.rec), have = n - h.data_offset;
        LSF_CHECK(have >= need, "%s: truncated: %lld vertices x %d bytes need %zu bytes from byte offset %zu, the file "
                  "has %zu", name.c_str(), h.vertices, h.rec, need, h.data_offset, have);
        sink.pc.data.reserve(size_t(h.vertices) * 4);
        for (long long p = 0; p < h.vertices; ++p) {
            const uint8_t* r = b + h.data_offset + size_t(p) * size_t(h.rec);
            double v[5] = {0, 0, 0, 0, 0};
            for (int k = 0; k < 5; ++k)
                if (const ScalarField* f = fields[k]) v[k] = detail::read_scalar(r + f->offset, f->kind, f->size);
            const char* err = sink.add(v[0], v[1], v[2], v[3], v[4]);
            LSF_CHECK(!err, "%s: vertex %lld at byte offset %zu: %s", name.c_str(), p, size_t(r - b), err);
        }
    } else {
        ByteLines in{b, n, h.data_offset, h.data_line};
        const int& line_no = in.line_no;
        long long p = 0;
        while (p < h.vertices) {
            LSF_CHECK(!in.at_end(), "%s: truncated: %lld of %lld vertices after line %d", name.c_str(), p,
                      h.vertices, line_no);
            std::vector<std::string> t = split_blanks(in.next());
            if (t.empty()) continue;
            LSF_CHECK(int(t.size()) == h.tokens, "%s:%d: %zu values, expected %d", name.c_str(), line_no, t.size(),
                      h.tokens);
            double v[5] = {0, 0, 0, 0, 0};
            for (int k = 0; k < 5; ++k) {
                auto it = h.txt.find(keys[k]);
                if (it == h.txt.end()) continue;
                const std::string& s = t[size_t(it->second.offset)];
                LSF_CHECK(parse_double(s, &v[k]), "%s:%d: bad number '%s' for %s", name.c_str(), line_no, s.c_str(),
                          keys[k]);
            }
            const char* err = sink.add(v[0], v[1], v[2], v[3], v[4]);
            LSF_CHECK(!err, "%s:%d: %s", name.c_str(), line_no, err);
            ++p;
        }
    }
    LSF_CHECK(sink.pc.size() > 0, "%s: all %lld vertices have non-finite coordinates", name.c_str(), h.vertices);
    return std::move(sink.pc);
}

PointCloud read_ply(const std::string& path) {
    std::vector<uint8_t> b = read_file_bytes(path);
    return parse_ply(b.data(), b.size(), path);
}

void write_ply(const std::string& path, const PointCloud& pc, bool binary,
               const std::vector<std::pair<int, int>>& edges) {
    int64_t n = pc.size();
    LSF_CHECK(pc.dim >= 4, "%s: PLY writer needs x y z intensity (dim >= 4), got dim %d", path.c_str(), pc.dim);
    bool ring = pc.has_ring();
    LSF_CHECK(!ring || int64_t(pc.ring.size()) == n, "%s: %zu rings for %lld points", path.c_str(), pc.ring.size(),
              (long long)n);
    for (const auto& e : edges)
        LSF_CHECK(e.first >= 0 && e.second >= 0 && e.first < n && e.second < n, "%s: edge (%d, %d) out of range",
                  path.c_str(), e.first, e.second);
    std::string s = strprintf("ply\nformat %s 1.0\ncomment written by lsf3d\nelement vertex %lld\n",
                              binary ? "binary_little_endian" : "ascii", (long long)n);
    s += "property float x\nproperty float y\nproperty float z\nproperty float intensity\n";
    if (ring) s += "property uchar ring\n";
    if (!edges.empty()) s += strprintf("element edge %zu\nproperty int vertex1\nproperty int vertex2\n", edges.size());
    s += "end_header\n";
    char buf[128];
    for (int64_t i = 0; i < n; ++i) {
        const float* p = pc.point(i);
        if (binary) {
            s.append(reinterpret_cast<const char*>(p), 16);
            if (ring) s += char(pc.ring[size_t(i)]);
        } else {
            int k = std::snprintf(buf, sizeof(buf), "%.9g %.9g %.9g %.9g", double(p[0]), double(p[1]), double(p[2]),
                                  double(p[3]));
            if (ring) k += std::snprintf(buf + k, sizeof(buf) - size_t(k), " %d", int(pc.ring[size_t(i)]));
            s.append(buf, size_t(k));
            s += '\n';
        }
    }
    for (const auto& e : edges) {
        if (binary) {
            int32_t v[2] = {e.first, e.second};
            s.append(reinterpret_cast<const char*>(v), 8);
        } else {
            s += strprintf("%d %d\n", e.first, e.second);
        }
    }
    write_file_atomic(path, s);
}

void write_ply_with_boxes(const std::string& path, const PointCloud& pc, const std::vector<Box3D>& boxes, bool binary) {
    LSF_CHECK(pc.dim >= 4, "%s: PLY writer needs dim >= 4, got %d", path.c_str(), pc.dim);
    PointCloud all;
    all.dim = 4;
    int64_t n = pc.size();
    LSF_CHECK(n + int64_t(boxes.size()) * 8 < (int64_t(1) << 31), "%s: too many vertices for PLY int indices",
              path.c_str());
    all.data.reserve(size_t(n + int64_t(boxes.size()) * 8) * 4);
    for (int64_t i = 0; i < n; ++i) all.data.insert(all.data.end(), pc.point(i), pc.point(i) + 4);
    if (pc.has_ring()) all.ring = pc.ring;
    std::vector<std::pair<int, int>> edges;
    static const int kEdges[12][2] = {{0, 1}, {1, 2}, {2, 3}, {3, 0}, {4, 5}, {5, 6},
                                      {6, 7}, {7, 4}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};
    for (const Box3D& b : boxes) {
        int base = int(all.size());
        for (const Vec3& c : box_corners(b)) {
            all.data.insert(all.data.end(), {float(c[0]), float(c[1]), float(c[2]), 0.f});
            if (pc.has_ring()) all.ring.push_back(0);
        }
        for (const auto& e : kEdges) edges.push_back({base + e[0], base + e[1]});
    }
    write_ply(path, all, binary, edges);
}

}  // namespace lsf
