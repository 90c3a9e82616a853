// The checkpoint file format: CRC-32 (zlib's), writer and validating reader (layout in docs/checkpoint.md).
// Little-endian only (x86-64, aarch64); the header carries the total size so truncation is caught
// before any record is parsed, and each record carries its own CRC so corruption names the record.
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <set>

#include <zlib.h>

#include "nn/checkpoint.h"

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "the checkpoint format is little-endian");

namespace lsf::nn {
namespace {

constexpr char kMagic[8] = {'L', 'S', 'F', '3', 'D', 'C', 'K', 'P'};
constexpr size_t kHeaderSize = 32;
constexpr size_t kRecordHead = 16;  // kind u8, dtype u8, ndim u16, name_len u32, payload_len u64
constexpr uint8_t kKindTensor = 1, kKindText = 2;
constexpr int kMaxDims = 8;

template <class T> void put(std::vector<uint8_t>& b, T v) {
    const uint8_t* p = reinterpret_cast<const uint8_t*>(&v);
    b.insert(b.end(), p, p + sizeof(T));
}
template <class T> T get(const uint8_t* p) {
    T v;
    std::memcpy(&v, p, sizeof(T));
    return v;
}

bool valid_dtype(uint8_t d) { return d <= uint8_t(DType::u8); }

// One record's bytes before its payload: head, dims, name.
std::vector<uint8_t> record_head(uint8_t kind, uint8_t dtype, const Shape& shape, const std::string& name,
                                 uint64_t payload) {
    std::vector<uint8_t> b;
    put<uint8_t>(b, kind);
    put<uint8_t>(b, dtype);
    put<uint16_t>(b, uint16_t(shape.size()));
    put<uint32_t>(b, uint32_t(name.size()));
    put<uint64_t>(b, payload);
    for (int64_t d : shape) put<int64_t>(b, d);
    b.insert(b.end(), name.begin(), name.end());
    return b;
}

}  // namespace

uint32_t crc32_update(uint32_t crc, const void* data, size_t n) {
    return uint32_t(crc32_z(crc, static_cast<const Bytef*>(data), n));  // zlib's CRC-32
}

const Tensor* CheckpointData::find_tensor(const std::string& name) const {
    for (const NamedTensor& t : tensors)
        if (t.name == name) return &t.tensor;
    return nullptr;
}

const std::string* CheckpointData::find_text(const std::string& name) const {
    for (const auto& t : texts)
        if (t.first == name) return &t.second;
    return nullptr;
}

void checkpoint_write(const std::string& path, const CheckpointData& data) {
    std::set<std::string> names;
    for (const NamedTensor& t : data.tensors) {
        LSF_CHECK(names.insert(t.name).second, "checkpoint '%s': duplicate entry '%s'", path.c_str(), t.name.c_str());
        LSF_CHECK(t.tensor.dim() <= kMaxDims, "checkpoint '%s': '%s' has %lld dims (max %d)", path.c_str(),
                  t.name.c_str(), (long long)t.tensor.dim(), kMaxDims);
    }
    for (const auto& t : data.texts)
        LSF_CHECK(names.insert(t.first).second, "checkpoint '%s': duplicate entry '%s'", path.c_str(), t.first.c_str());
    uint64_t total = kHeaderSize;
    for (const NamedTensor& t : data.tensors)
        total += kRecordHead + 8 * t.tensor.dim() + t.name.size() + t.tensor.nbytes() + 4;
    for (const auto& t : data.texts) total += kRecordHead + t.first.size() + t.second.size() + 4;

    std::vector<uint8_t> header(kMagic, kMagic + 8);
    put<uint32_t>(header, kCheckpointVersion);
    put<uint32_t>(header, uint32_t(data.tensors.size() + data.texts.size()));
    put<uint64_t>(header, total);
    put<uint32_t>(header, crc32_update(0, header.data(), header.size()));
    put<uint32_t>(header, 0);

    const std::string tmp = path + ".tmp." + std::to_string(getpid());
    FILE* f = std::fopen(tmp.c_str(), "wb");
    LSF_CHECK(f, "checkpoint '%s': cannot create '%s': %s", path.c_str(), tmp.c_str(), std::strerror(errno));
    bool ok = std::fwrite(header.data(), 1, header.size(), f) == header.size();
    auto write_record = [&](uint8_t kind, uint8_t dtype, const Shape& shape, const std::string& name, const void* p,
                            uint64_t n) {
        std::vector<uint8_t> head = record_head(kind, dtype, shape, name, n);
        uint32_t crc = crc32_update(crc32_update(0, head.data(), head.size()), p, size_t(n));
        ok = ok && std::fwrite(head.data(), 1, head.size(), f) == head.size();
        ok = ok && (n == 0 || std::fwrite(p, 1, size_t(n), f) == n);
        ok = ok && std::fwrite(&crc, 1, 4, f) == 4;
    };
    for (const NamedTensor& t : data.tensors)
        write_record(kKindTensor, uint8_t(t.tensor.dtype()), t.tensor.shape(), t.name, t.tensor.raw(),
                     t.tensor.nbytes());
    for (const auto& t : data.texts) write_record(kKindText, 0, {}, t.first, t.second.data(), t.second.size());
    ok = ok && std::fflush(f) == 0 && fsync(fileno(f)) == 0;
    const int err = errno;
    ok = (std::fclose(f) == 0) && ok;
    if (!ok) {
        std::remove(tmp.c_str());
        LSF_FAIL("checkpoint '%s': writing '%s' failed: %s", path.c_str(), tmp.c_str(), std::strerror(err));
    }
    if (std::rename(tmp.c_str(), path.c_str()) != 0) {
        const int e = errno;
        std::remove(tmp.c_str());
        LSF_FAIL("checkpoint '%s': rename from '%s' failed: %s", path.c_str(), tmp.c_str(), std::strerror(e));
    }
}

namespace {
std::vector<uint8_t> read_file(const std::string& path) {
    struct stat st {};
    LSF_CHECK(::stat(path.c_str(), &st) == 0, "checkpoint '%s': cannot open: %s", path.c_str(), std::strerror(errno));
    LSF_CHECK(!S_ISDIR(st.st_mode), "checkpoint '%s' is a directory, not a checkpoint file (give one of its files, "
              "e.g. %s/checkpoint_epoch_N.lsf)", path.c_str(), path.c_str());
    LSF_CHECK(S_ISREG(st.st_mode), "checkpoint '%s' is not a regular file", path.c_str());
    FILE* f = std::fopen(path.c_str(), "rb");
    LSF_CHECK(f, "checkpoint '%s': cannot open: %s", path.c_str(), std::strerror(errno));
    std::vector<uint8_t> bytes;
    if (std::fseek(f, 0, SEEK_END) == 0) {
        const long size = std::ftell(f);
        if (size > 0) bytes.resize(size_t(size));
        std::rewind(f);
    }
    const size_t got = bytes.empty() ? 0 : std::fread(bytes.data(), 1, bytes.size(), f);
    const bool err = std::ferror(f);
    std::fclose(f);
    LSF_CHECK(!err, "checkpoint '%s': read error", path.c_str());
    bytes.resize(got);
    return bytes;
}
}  // namespace

CheckpointData checkpoint_read(const std::string& path) { return checkpoint_parse(read_file(path), path); }

CheckpointData checkpoint_parse(const std::vector<uint8_t>& bytes, const std::string& path) {
    const char* file = path.c_str();
    const uint64_t size = bytes.size();
    const uint8_t* b = bytes.data();
    LSF_CHECK(size >= kHeaderSize, "checkpoint '%s': %llu bytes, too short for the %zu-byte header (truncated?)", file,
              (unsigned long long)size, kHeaderSize);
    LSF_CHECK(std::memcmp(b, kMagic, 8) == 0, "checkpoint '%s': bad magic at byte 0 (not an lsf3d checkpoint)", file);
    LSF_CHECK(get<uint32_t>(b + 24) == crc32_update(0, b, 24),
              "checkpoint '%s': header checksum mismatch (bytes 0-23 are corrupt)", file);
    LSF_CHECK(get<uint32_t>(b + 28) == 0, "checkpoint '%s': reserved header bytes 28-31 are not zero (corrupt)", file);
    const uint32_t version = get<uint32_t>(b + 8);
    LSF_CHECK(version == kCheckpointVersion,
              "checkpoint '%s': format version %u at byte 8; this build reads version %u", file, version,
              kCheckpointVersion);
    const uint32_t count = get<uint32_t>(b + 12);
    const uint64_t expect = get<uint64_t>(b + 16);
    LSF_CHECK(size >= expect, "checkpoint '%s' is truncated: the header says %llu bytes, the file ends at byte %llu",
              file, (unsigned long long)expect, (unsigned long long)size);
    LSF_CHECK(size == expect, "checkpoint '%s': %llu unexpected bytes after byte %llu (the header says %llu bytes)",
              file, (unsigned long long)(size - expect), (unsigned long long)expect, (unsigned long long)expect);

    CheckpointData out;
    std::set<std::string> names;
    uint64_t pos = kHeaderSize;
    for (uint32_t r = 0; r < count; ++r) {
        const uint64_t start = pos;
        LSF_CHECK(size - pos >= kRecordHead,
                  "checkpoint '%s': record %u at byte %llu: header runs past the end (byte %llu)", file, r,
                  (unsigned long long)start, (unsigned long long)size);
        const uint8_t kind = b[pos], dtype = b[pos + 1];
        const uint16_t ndim = get<uint16_t>(b + pos + 2);
        const uint32_t name_len = get<uint32_t>(b + pos + 4);
        const uint64_t payload = get<uint64_t>(b + pos + 8);
        LSF_CHECK(ndim <= kMaxDims, "checkpoint '%s': record %u at byte %llu: %u dims (max %d)", file, r,
                  (unsigned long long)start, ndim, kMaxDims);
        const uint64_t body = 8ull * ndim + name_len;
        LSF_CHECK(
            size - pos - kRecordHead >= body && size - pos - kRecordHead - body >= 4 &&
                payload <= size - pos - kRecordHead - body - 4,
            "checkpoint '%s': record %u at byte %llu: lengths (name %u, payload %llu) run past the end (byte %llu)",
            file, r, (unsigned long long)start, name_len, (unsigned long long)payload, (unsigned long long)size);
        const uint64_t data_at = pos + kRecordHead + body, end = data_at + payload;
        const std::string name(reinterpret_cast<const char*>(b + pos + kRecordHead + 8 * ndim), name_len);
        LSF_CHECK(get<uint32_t>(b + end) == crc32_update(0, b + start, size_t(end - start)),
                  "checkpoint '%s': checksum mismatch in record %u '%s' (bytes %llu-%llu are corrupt)", file, r,
                  name.c_str(), (unsigned long long)start, (unsigned long long)end + 3);
        LSF_CHECK(names.insert(name).second, "checkpoint '%s': record %u at byte %llu: duplicate name '%s'", file, r,
                  (unsigned long long)start, name.c_str());
        if (kind == kKindTensor) {
            LSF_CHECK(valid_dtype(dtype), "checkpoint '%s': record %u '%s' at byte %llu: unknown dtype code %u", file,
                      r, name.c_str(), (unsigned long long)start + 1, dtype);
            Shape shape(ndim);
            uint64_t numel = 1;  // kept <= payload so the product cannot overflow
            for (int d = 0; d < ndim; ++d) {
                const int64_t n = get<int64_t>(b + pos + kRecordHead + 8 * d);
                LSF_CHECK(n >= 0 && (n == 0 || numel <= payload / uint64_t(n)),
                          "checkpoint '%s': record %u '%s': bad dimension %lld at byte %llu", file, r, name.c_str(),
                          (long long)n, (unsigned long long)(pos + kRecordHead + 8 * d));
                numel *= uint64_t(n);
                shape[size_t(d)] = n;
            }
            Tensor t = Tensor::empty(shape, DType(dtype));
            LSF_CHECK(t.nbytes() == payload,
                      "checkpoint '%s': record %u '%s' at byte %llu: %s needs %zu bytes, record has %llu", file, r,
                      name.c_str(), (unsigned long long)start, t.str().c_str(), t.nbytes(),
                      (unsigned long long)payload);
            if (payload) std::memcpy(t.raw(), b + data_at, size_t(payload));
            out.tensors.push_back({name, t});
        } else {
            LSF_CHECK(kind == kKindText, "checkpoint '%s': record %u '%s' at byte %llu: unknown record kind %u", file,
                      r, name.c_str(), (unsigned long long)start, kind);
            LSF_CHECK(dtype == 0 && ndim == 0, "checkpoint '%s': text record %u '%s' at byte %llu has a dtype or shape",
                      file, r, name.c_str(), (unsigned long long)start);
            out.texts.push_back({name, std::string(reinterpret_cast<const char*>(b + data_at), size_t(payload))});
        }
        pos = end + 4;
    }
    LSF_CHECK(pos == size, "checkpoint '%s': %u records end at byte %llu but the file has %llu bytes", file, count,
              (unsigned long long)pos, (unsigned long long)size);
    return out;
}

}  // namespace lsf::nn
