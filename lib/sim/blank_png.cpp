// blank_png (blank_png.h): PNG (ISO/IEC 15948) = signature, IHDR, IDAT (zlib, RFC 1950, around
// deflate, RFC 1951), IEND. The raw image is all zero bytes (filter 0 + black pixels), encoded as
// one literal 0 followed by <length, distance 1> matches with the fixed Huffman code.
#include "lib/sim/blank_png.h"

#include <zlib.h>

#include <string>

#include "lib/core/check.h"

namespace lsf::sim {

namespace {

// Deflate bit writer: bits go LSB first; Huffman codes are written from their most significant bit.
struct Bits {
    std::vector<uint8_t> out;
    uint32_t acc = 0;
    int n = 0;
    void put(uint32_t v, int count) {  // plain value, LSB first
        for (int i = 0; i < count; ++i) push((v >> i) & 1u);
    }
    void code(uint32_t c, int len) {  // Huffman code, MSB first
        for (int i = len - 1; i >= 0; --i) push((c >> i) & 1u);
    }
    void push(uint32_t bit) {
        acc |= bit << n;
        if (++n == 8) {
            out.push_back(uint8_t(acc));
            acc = 0;
            n = 0;
        }
    }
    void flush() {
        if (n) out.push_back(uint8_t(acc));
        acc = 0;
        n = 0;
    }
};

void be32(std::vector<uint8_t>* v, uint32_t x) {
    for (int s = 24; s >= 0; s -= 8) v->push_back(uint8_t(x >> s));
}

void chunk(std::vector<uint8_t>* png, const char* type, const std::vector<uint8_t>& data) {
    be32(png, uint32_t(data.size()));
    std::vector<uint8_t> td(type, type + 4);
    td.insert(td.end(), data.begin(), data.end());
    png->insert(png->end(), td.begin(), td.end());
    be32(png, uint32_t(crc32_z(0, td.data(), td.size())));  // zlib's CRC-32 (the PNG chunk CRC)
}

}  // namespace

std::vector<uint8_t> blank_png(int width, int height) {
    LSF_CHECK(width > 0 && height > 0 && width <= 100000 && height <= 100000, "blank_png: bad size %d x %d", width,
              height);
    const uint64_t row = 1 + (uint64_t(width) + 7) / 8, total = row * uint64_t(height);
    Bits b;
    b.put(1, 1);      // BFINAL
    b.put(1, 2);      // BTYPE = 01, fixed Huffman
    b.code(0x30, 8);  // literal 0
    uint64_t left = total - 1;
    while (left > 0) {
        if (left >= 258 || left > 10) {
            uint64_t len = left >= 258 ? 258 : 10;
            if (len == 258)
                b.code(0xC5, 8);  // length code 285 (258)
            else
                b.code(uint32_t(len - 2), 7);  // codes 257..264 = lengths 3..10
            b.code(0, 5);                      // distance code 0 = distance 1
            left -= len;
        } else if (left >= 3) {
            b.code(uint32_t(left - 2), 7);
            b.code(0, 5);
            left = 0;
        } else {
            b.code(0x30, 8);
            --left;
        }
    }
    b.code(0, 7);  // end of block (256)
    b.flush();
    std::vector<uint8_t> z = {0x78, 0x01};
    z.insert(z.end(), b.out.begin(), b.out.end());
    uint32_t a = 1, s2 = uint32_t(total % 65521);  // Adler-32 of `total` zero bytes
    be32(&z, (s2 << 16) | a);

    std::vector<uint8_t> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
    std::vector<uint8_t> ihdr;
    be32(&ihdr, uint32_t(width));
    be32(&ihdr, uint32_t(height));
    ihdr.insert(ihdr.end(), {1, 0, 0, 0, 0});  // bit depth 1, grayscale, deflate, filter 0, no interlace
    chunk(&png, "IHDR", ihdr);
    chunk(&png, "IDAT", z);
    chunk(&png, "IEND", {});
    return png;
}

}  // namespace lsf::sim
