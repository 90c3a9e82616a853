// Small file helpers shared by the readers and writers of lib/io: whole-file reads with clear
// errors, and atomic writes (NAME.tmp.PID, then rename) so a crash never leaves a half file.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace lsf {

std::vector<uint8_t> read_file_bytes(const std::string& path);  // throws naming the file
std::string read_file_text(const std::string& path);
bool file_exists(const std::string& path);
int64_t file_size(const std::string& path);  // -1 when missing

// Writes bytes to path.tmp.PID, flushes, renames over path. Creates no directories.
void write_file_atomic(const std::string& path, const void* data, size_t n);
void write_file_atomic(const std::string& path, const std::string& text);

// Shortest "%.Ng" text (N = 1..17) that reads back to exactly v.
std::string format_double_exact(double v);
// Strict number parse of a whole token: no trailing characters. Returns false on failure.
bool parse_double(const std::string& tok, double* out);
bool parse_int(const std::string& tok, long long* out);
// Split on blanks (space, tab, \r).
std::vector<std::string> split_blanks(const std::string& line);
// Split text on '\n': element i is line i + 1 (a final '\n' adds no empty line).
std::vector<std::string> split_lines(const std::string& text);

// Line cursor over bytes b[pos, n) that may continue with binary data (PCD / PLY headers and
// ascii bodies): next() returns the line without its '\n', counts it in line_no and leaves pos
// on the first byte after it.
struct ByteLines {
    const uint8_t* b = nullptr;
    size_t n = 0, pos = 0;
    int line_no = 0;  // lines read so far (1-based number of the last one)
    bool at_end() const { return pos >= n; }
    std::string next();
};

}  // namespace lsf
