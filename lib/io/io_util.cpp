// File helpers for lib/io (see io_util.h): whole-file reads, atomic writes, exact number text.
#include "lib/io/io_util.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "lib/core/check.h"

namespace lsf {

std::vector<uint8_t> read_file_bytes(const std::string& path) {
    FILE* f = std::fopen(path.c_str(), "rb");
    LSF_CHECK(f, "%s: cannot open (%s)", path.c_str(), std::strerror(errno));
    std::vector<uint8_t> out;
    struct stat st {};
    if (fstat(fileno(f), &st) == 0 && S_ISDIR(st.st_mode)) {
        std::fclose(f);
        LSF_FAIL("%s: is a directory, not a file", path.c_str());
    }
    if (S_ISREG(st.st_mode)) out.reserve(size_t(st.st_size));
    uint8_t buf[1 << 16];
    size_t n;
    while ((n = std::fread(buf, 1, sizeof(buf), f)) > 0) out.insert(out.end(), buf, buf + n);
    bool err = std::ferror(f);
    std::fclose(f);
    LSF_CHECK(!err, "%s: read error after %zu bytes", path.c_str(), out.size());
    return out;
}

std::string read_file_text(const std::string& path) {
    std::vector<uint8_t> b = read_file_bytes(path);
    return std::string(b.begin(), b.end());
}

std::vector<std::string> split_lines(const std::string& text) {
    std::vector<std::string> lines;
    size_t pos = 0;
    while (pos < text.size()) {
        size_t e = text.find('\n', pos);
        if (e == std::string::npos) e = text.size();
        lines.push_back(text.substr(pos, e - pos));
        pos = e + 1;
    }
    return lines;
}

std::string ByteLines::next() {
    size_t e = pos;
    while (e < n && b[e] != '\n') ++e;
    std::string line(reinterpret_cast<const char*>(b + pos), e - pos);
    pos = e < n ? e + 1 : n;
    ++line_no;
    return line;
}

bool file_exists(const std::string& path) {
    struct stat st {};
    return ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

int64_t file_size(const std::string& path) {
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) return -1;
    return int64_t(st.st_size);
}

void write_file_atomic(const std::string& path, const void* data, size_t n) {
    std::string tmp = path + ".tmp." + std::to_string(getpid());
    FILE* f = std::fopen(tmp.c_str(), "wb");
    LSF_CHECK(f, "%s: cannot create (%s)", tmp.c_str(), std::strerror(errno));
    size_t w = n ? std::fwrite(data, 1, n, f) : 0;
    bool ok = (w == n) && std::fflush(f) == 0;
    ok = (std::fclose(f) == 0) && ok;
    if (!ok) {
        std::remove(tmp.c_str());
        LSF_FAIL("%s: write failed (%zu of %zu bytes)", path.c_str(), w, n);
    }
    if (std::rename(tmp.c_str(), path.c_str()) != 0) {
        int e = errno;
        std::remove(tmp.c_str());
        LSF_FAIL("%s: cannot rename from %s (%s)", path.c_str(), tmp.c_str(), std::strerror(e));
    }
}

void write_file_atomic(const std::string& path, const std::string& text) {
    write_file_atomic(path, text.data(), text.size());
}

std::string format_double_exact(double v) {
    char buf[40];
    if (v == 0) return std::signbit(v) ? "-0" : "0";
    for (int p = 1; p <= 17; ++p) {
        std::snprintf(buf, sizeof(buf), "%.*g", p, v);
        if (std::strtod(buf, nullptr) == v) break;
    }
    return buf;
}

bool parse_double(const std::string& tok, double* out) {
    if (tok.empty()) return false;
    const char* s = tok.c_str();
    char* end = nullptr;
    errno = 0;
    double v = std::strtod(s, &end);
    if (end == s || *end != 0) return false;
    *out = v;
    return true;
}

bool parse_int(const std::string& tok, long long* out) {
    if (tok.empty()) return false;
    const char* s = tok.c_str();
    char* end = nullptr;
    errno = 0;
    long long v = std::strtoll(s, &end, 10);
    if (end == s || *end != 0 || errno == ERANGE) return false;
    *out = v;
    return true;
}

std::vector<std::string> split_blanks(const std::string& line) {
    std::vector<std::string> out;
    size_t i = 0, n = line.size();
    while (i < n) {
        while (i < n && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
        size_t j = i;
        while (j < n && line[j] != ' ' && line[j] != '\t' && line[j] != '\r') ++j;
        if (j > i) out.push_back(line.substr(i, j - i));
        i = j;
    }
    return out;
}

}  // namespace lsf
