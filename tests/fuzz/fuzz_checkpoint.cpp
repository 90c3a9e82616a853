// libFuzzer target: checkpoint bytes -> nn::CheckpointData (nn/checkpoint_format.cpp). Each input
// is parsed as it is and once more with every CRC-32 recomputed (header and records, walked
// leniently), so mutations reach the record parser behind the checksums. Bad bytes may only throw
// lsf::Error; an accepted checkpoint has unique names and tensors whose size matches their shape.
#include <cstring>
#include <set>
#include <string>
#include <vector>

#include "nn/checkpoint.h"
#include "tests/fuzz/fuzz_common.h"

// The parser never runs autograd, but lib/core/tensor.cpp references it; this target links the
// tensor sources alone, so these two are defined here and must never be reached.
namespace lsf {
void backward(const Tensor&) { std::abort(); }
void backward(const Tensor&, const Tensor&) { std::abort(); }
}  // namespace lsf

namespace {

template <class T> T get(const uint8_t* p) {
    T v;
    std::memcpy(&v, p, sizeof(T));
    return v;
}

// Rewrites the header CRC and each record's CRC (layout: docs/checkpoint.md) where they fit.
void fix_crcs(std::vector<uint8_t>& b) {
    if (b.size() < 32) return;
    const uint32_t h = lsf::nn::crc32_update(0, b.data(), 24);
    std::memcpy(b.data() + 24, &h, 4);
    const uint32_t count = get<uint32_t>(b.data() + 12);
    uint64_t pos = 32;
    for (uint32_t r = 0; r < count && b.size() - pos >= 16; ++r) {
        const uint64_t body = 8ull * get<uint16_t>(b.data() + pos + 2) + get<uint32_t>(b.data() + pos + 4);
        const uint64_t payload = get<uint64_t>(b.data() + pos + 8), room = b.size() - pos - 16;
        if (body > room || payload > room - body || room - body - payload < 4) return;
        const uint64_t end = pos + 16 + body + payload;
        const uint32_t c = lsf::nn::crc32_update(0, b.data() + pos, size_t(end - pos));
        std::memcpy(b.data() + end, &c, 4);
        pos = end + 4;
    }
}

void parse(const std::vector<uint8_t>& bytes) {
    try {
        const lsf::nn::CheckpointData d = lsf::nn::checkpoint_parse(bytes, "fuzz.lsf");
        std::set<std::string> names;
        size_t total = 32;
        for (const lsf::nn::NamedTensor& t : d.tensors) {
            LSF_FUZZ_REQUIRE(names.insert(t.name).second);
            int64_t numel = 1;
            for (int64_t s : t.tensor.shape()) numel *= s;
            LSF_FUZZ_REQUIRE(numel == t.tensor.numel());
            total += 16 + 8 * t.tensor.shape().size() + t.name.size() + t.tensor.nbytes() + 4;
        }
        for (const auto& t : d.texts) {
            LSF_FUZZ_REQUIRE(names.insert(t.first).second);
            total += 16 + t.first.size() + t.second.size() + 4;
        }
        LSF_FUZZ_REQUIRE(total == bytes.size());
    } catch (const lsf::Error&) {
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    std::vector<uint8_t> bytes(data, data + size);
    parse(bytes);
    fix_crcs(bytes);
    parse(bytes);
    return 0;
}
