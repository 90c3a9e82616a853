// Typed scalar fields of binary point records, shared by the PCD and PLY codecs: a field is
// (kind I/U/F, size in bytes, byte offset inside the record). Internal to lib/io.
#pragma once
#include <cstdint>
#include <cstring>
#include <string>

namespace lsf::detail {

struct ScalarField {
    char kind = 'F';  // 'I' signed, 'U' unsigned, 'F' float
    int size = 4;     // 1, 2, 4, 8 (F: 4 or 8)
    int offset = 0;   // byte offset in a binary record / token index in an ascii line
};

inline bool scalar_type_ok(char kind, int size) {
    if (kind == 'F') return size == 4 || size == 8;
    if (kind == 'I' || kind == 'U') return size == 1 || size == 2 || size == 4 || size == 8;
    return false;
}

// Reads one little-endian scalar at p (kind/size validated by scalar_type_ok beforehand).
inline double read_scalar(const uint8_t* p, char kind, int size) {
    if (kind == 'F') {
        if (size == 4) { float v; std::memcpy(&v, p, 4); return double(v); }
        double v; std::memcpy(&v, p, 8); return v;
    }
    if (kind == 'U') {
        if (size == 1) return double(p[0]);
        if (size == 2) { uint16_t v; std::memcpy(&v, p, 2); return double(v); }
        if (size == 4) { uint32_t v; std::memcpy(&v, p, 4); return double(v); }
        uint64_t v; std::memcpy(&v, p, 8); return double(v);
    }
    if (size == 1) return double(int8_t(p[0]));
    if (size == 2) { int16_t v; std::memcpy(&v, p, 2); return double(v); }
    if (size == 4) { int32_t v; std::memcpy(&v, p, 4); return double(v); }
    int64_t v; std::memcpy(&v, p, 8); return double(v);
}

}  // namespace lsf::detail

#include <cmath>
#include "lib/io/point_cloud.h"

namespace lsf::detail {

// Collects decoded points: drops points with non-finite x/y/z (organised clouds), rejects a
// non-finite intensity or a ring that is not an integer 0..255. add() returns nullptr on success
// or the reason; the caller adds the file position to the message.
struct PointSink {
    PointCloud pc;
    bool with_ring = false;
    int64_t dropped = 0;

    const char* add(double x, double y, double z, double intensity, double ring) {
        if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) { ++dropped; return nullptr; }
        if (!std::isfinite(intensity)) return "non-finite intensity";
        if (std::fabs(x) > 3e38 || std::fabs(y) > 3e38 || std::fabs(z) > 3e38 || std::fabs(intensity) > 3e38)
            return "value out of float32 range";
        if (with_ring && !(ring >= 0 && ring <= 255 && ring == std::floor(ring)))
            return "ring is not an integer 0..255";
        pc.data.push_back(float(x));
        pc.data.push_back(float(y));
        pc.data.push_back(float(z));
        pc.data.push_back(float(intensity));
        if (with_ring) pc.ring.push_back(uint8_t(ring));
        return nullptr;
    }
};

}  // namespace lsf::detail
