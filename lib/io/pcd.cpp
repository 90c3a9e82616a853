// PCD v0.7 reader and writer (PCL's format, docs/io.md): ASCII header, then DATA ascii
// (one point per line) or binary (packed array-of-structs right after the DATA line). Fields are
// mapped by name (x y z, optional intensity and ring); SIZE/TYPE/COUNT are honoured, other fields
// skipped. binary_compressed (LZF) is rejected with a clear message.
#include <cmath>
#include <cstdio>
#include <map>

#include "lib/core/check.h"
#include "lib/io/io_util.h"
#include "lib/io/point_cloud.h"
#include "lib/io/scalar_field.h"

namespace lsf {

using detail::PointSink;
using detail::ScalarField;

namespace {

struct PcdHeader {
    std::vector<std::string> fields;
    std::vector<int> size, count;
    std::vector<char> type;
    long long width = -1, height = -1, points = -1;
    std::string data;
    size_t data_offset = 0;  // first byte after the DATA line
    int data_line = 0;       // 1-based line number of the DATA line
};

// Reads header lines until DATA; every error names the file and line.
PcdHeader parse_pcd_header(const uint8_t* b, size_t n, const std::string& name) {
    PcdHeader h;
    ByteLines in{b, n};
    int& line_no = in.line_no;
    while (h.data.empty()) {
        LSF_CHECK(!in.at_end(), "%s: header ends at line %d without a DATA line", name.c_str(), line_no);
        std::vector<std::string> t = split_blanks(in.next());
        LSF_CHECK(line_no <= 1000, "%s: no DATA line in the first 1000 lines", name.c_str());
        if (t.empty() || t[0][0] == '#') continue;
        const std::string& k = t[0];
        auto num = [&](size_t i) {
            long long v;
            LSF_CHECK(parse_int(t[i], &v) && v >= 0 && v < (1LL << 40), "%s:%d: bad %s value '%s'", name.c_str(),
                      line_no, k.c_str(), t[i].c_str());
            return v;
        };
        if (k == "VERSION" || k == "VIEWPOINT") continue;
        if (k == "FIELDS" || k == "COLUMNS") {
            h.fields.assign(t.begin() + 1, t.end());
        } else if (k == "SIZE") {
            for (size_t i = 1; i < t.size(); ++i) h.size.push_back(int(num(i)));
        } else if (k == "COUNT") {
            for (size_t i = 1; i < t.size(); ++i) h.count.push_back(int(num(i)));
        } else if (k == "TYPE") {
            for (size_t i = 1; i < t.size(); ++i) {
                LSF_CHECK(t[i].size() == 1, "%s:%d: bad TYPE '%s'", name.c_str(), line_no, t[i].c_str());
                h.type.push_back(t[i][0]);
            }
        } else if (k == "WIDTH" || k == "HEIGHT" || k == "POINTS") {
            LSF_CHECK(t.size() == 2, "%s:%d: %s needs one value", name.c_str(), line_no, k.c_str());
            (k == "WIDTH" ? h.width : k == "HEIGHT" ? h.height : h.points) = num(1);
        } else if (k == "DATA") {
            LSF_CHECK(t.size() == 2, "%s:%d: DATA needs one value", name.c_str(), line_no);
            h.data = t[1];
        } else {
            LSF_FAIL("%s:%d: unknown PCD header keyword '%s'", name.c_str(), line_no, k.c_str());
        }
    }
    h.data_offset = in.pos;
    h.data_line = line_no;
    size_t nf = h.fields.size();
    LSF_CHECK(nf > 0, "%s: header has no FIELDS", name.c_str());
    if (h.count.empty()) h.count.assign(nf, 1);
    LSF_CHECK(h.size.size() == nf && h.type.size() == nf && h.count.size() == nf,
              "%s: FIELDS (%zu), SIZE (%zu), TYPE (%zu) and COUNT (%zu) differ in length", name.c_str(), nf,
              h.size.size(), h.type.size(), h.count.size());
    for (size_t i = 0; i < nf; ++i) {
        LSF_CHECK(detail::scalar_type_ok(h.type[i], h.size[i]), "%s: field '%s' has unsupported TYPE %c SIZE %d",
                  name.c_str(), h.fields[i].c_str(), h.type[i], h.size[i]);
        LSF_CHECK(h.count[i] >= 1 && h.count[i] <= 4096, "%s: field '%s' has COUNT %d", name.c_str(),
                  h.fields[i].c_str(), h.count[i]);
    }
    LSF_CHECK(h.width >= 0 && h.height >= 0, "%s: header needs WIDTH and HEIGHT", name.c_str());
    LSF_CHECK(h.width * h.height < (1LL << 40), "%s: WIDTH x HEIGHT too large", name.c_str());
    if (h.points < 0) h.points = h.width * h.height;
    LSF_CHECK(h.points == h.width * h.height, "%s: POINTS %lld != WIDTH x HEIGHT = %lld", name.c_str(),
              h.points, h.width * h.height);
    LSF_CHECK(h.points > 0, "%s: empty point cloud (POINTS 0)", name.c_str());
    return h;
}

}  // namespace

PointCloud parse_pcd(const uint8_t* b, size_t n, const std::string& name) {
    PcdHeader h = parse_pcd_header(b, n, name);
    // Locate x y z intensity ring: (byte offset in a binary record, token index in an ascii line).
    std::map<std::string, ScalarField> bin, txt;
    int rec = 0, tokens = 0;
    for (size_t i = 0; i < h.fields.size(); ++i) {
        const std::string& f = h.fields[i];
        if (!bin.count(f) && f != "_") {
            bin[f] = {h.type[i], h.size[i], rec};
            txt[f] = {h.type[i], h.size[i], tokens};
        }
        rec += h.size[i] * h.count[i];
        tokens += h.count[i];
    }
    for (const char* req : {"x", "y", "z"})
        LSF_CHECK(bin.count(req), "%s: PCD has no field '%s' (FIELDS line)", name.c_str(), req);
    PointSink sink;
    sink.with_ring = bin.count("ring") > 0;
    const char* keys[5] = {"x", "y", "z", "intensity", "ring"};
    const ScalarField* fields[5] = {nullptr, nullptr, nullptr, nullptr, nullptr};  // binary offsets, by key
    for (int k = 0; k < 5; ++k)
        if (auto it = bin.find(keys[k]); it != bin.end()) fields[k] = &it->second;
    if (h.data == "binary") {
        size_t need = size_t(h.points) * size_t(rec), have = n - h.data_offset;
        LSF_CHECK(have >= need, "%s: truncated: %lld points x %d bytes need %zu bytes of data from byte offset %zu, "
                  "the file has %zu", name.c_str(), h.points, rec, need, h.data_offset, have);
        LSF_CHECK(have == need, "%s: %zu unexpected bytes after the point data (ends at byte offset %zu)",
                  name.c_str(), have - need, h.data_offset + need);
        sink.pc.data.reserve(size_t(h.points) * 4);
        for (long long p = 0; p < h.points; ++p) {
            const uint8_t* r = b + h.data_offset + size_t(p) * size_t(rec);
            double v[5] = {0, 0, 0, 0, 0};
            for (int k = 0; k < 5; ++k)
                if (const ScalarField* f = fields[k]) v[k] = detail::read_scalar(r + f->offset, f->kind, f->size);
            const char* err = sink.add(v[0], v[1], v[2], v[3], v[4]);
            LSF_CHECK(!err, "%s: point %lld at byte offset %zu: %s", name.c_str(), p, size_t(r - b), err);
        }
    } else if (h.data == "ascii") {
        ByteLines in{b, n, h.data_offset, h.data_line};
        const int& line_no = in.line_no;
        long long p = 0;
        while (p < h.points) {
            LSF_CHECK(!in.at_end(), "%s: truncated: %lld of %lld points after line %d", name.c_str(), p, h.points,
                      line_no);
            std::vector<std::string> t = split_blanks(in.next());
            if (t.empty()) continue;
            LSF_CHECK(int(t.size()) == tokens, "%s:%d: %zu values, expected %d", name.c_str(), line_no, t.size(),
                      tokens);
            double v[5] = {0, 0, 0, 0, 0};
            for (int k = 0; k < 5; ++k) {
                auto it = txt.find(keys[k]);
                if (it == txt.end()) continue;
                const std::string& s = t[size_t(it->second.offset)];
                LSF_CHECK(parse_double(s, &v[k]), "%s:%d: bad number '%s' for %s", name.c_str(), line_no, s.c_str(),
                          keys[k]);
            }
            const char* err = sink.add(v[0], v[1], v[2], v[3], v[4]);
            LSF_CHECK(!err, "%s:%d: %s", name.c_str(), line_no, err);
            ++p;
        }
        for (size_t pos = in.pos; pos < n; ++pos)
            LSF_CHECK(b[pos] == ' ' || b[pos] == '\n' || b[pos] == '\r' || b[pos] == '\t',
                      "%s: unexpected data after the last of %lld points (byte offset %zu)", name.c_str(), h.points, pos);
    } else if (h.data == "binary_compressed") {
        LSF_FAIL("%s: DATA binary_compressed (LZF) is not supported; convert with pcl_convert_pcd_ascii_binary "
                 "FILE OUT 1", name.c_str());
    } else {
        LSF_FAIL("%s:%d: unknown DATA type '%s'", name.c_str(), h.data_line, h.data.c_str());
    }
    LSF_CHECK(sink.pc.size() > 0, "%s: all %lld points have non-finite coordinates", name.c_str(), h.points);
    return std::move(sink.pc);
}

PointCloud read_pcd(const std::string& path) {
    std::vector<uint8_t> b = read_file_bytes(path);
    return parse_pcd(b.data(), b.size(), path);
}

void write_pcd(const std::string& path, const PointCloud& pc, bool binary) {
    int64_t n = pc.size();
    LSF_CHECK(pc.dim >= 4, "%s: PCD writer needs x y z intensity (dim >= 4), got dim %d", path.c_str(), pc.dim);
    bool ring = pc.has_ring();
    LSF_CHECK(!ring || int64_t(pc.ring.size()) == n, "%s: %zu rings for %lld points", path.c_str(), pc.ring.size(),
              (long long)n);
    std::string s = "# .PCD v0.7 - Point Cloud Data file format (written by lsf3d)\nVERSION 0.7\n";
    s += ring ? "FIELDS x y z intensity ring\nSIZE 4 4 4 4 2\nTYPE F F F F U\nCOUNT 1 1 1 1 1\n"
              : "FIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n";
    s += strprintf("WIDTH %lld\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS %lld\nDATA %s\n", (long long)n,
                   (long long)n, binary ? "binary" : "ascii");
    char buf[128];
    for (int64_t i = 0; i < n; ++i) {
        const float* p = pc.point(i);
        if (binary) {
            s.append(reinterpret_cast<const char*>(p), 16);
            if (ring) {
                uint16_t r = pc.ring[size_t(i)];
                s.append(reinterpret_cast<const char*>(&r), 2);
            }
        } else {
            int k = std::snprintf(buf, sizeof(buf), "%.9g %.9g %.9g %.9g", double(p[0]), double(p[1]), double(p[2]),
                                  double(p[3]));
            if (ring) k += std::snprintf(buf + k, sizeof(buf) - size_t(k), " %d", int(pc.ring[size_t(i)]));
            s.append(buf, size_t(k));
            s += '\n';
        }
    }
    write_file_atomic(path, s);
}

}  // namespace lsf
