// Error formatting for LSF_CHECK / LSF_FAIL.
#include "lib/core/check.h"

#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <vector>

namespace lsf {

std::string strprintf(const char* fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    va_list ap2;
    va_copy(ap2, ap);
    int n = std::vsnprintf(nullptr, 0, fmt, ap);
    va_end(ap);
    std::string out;
    if (n > 0) {
        out.resize(size_t(n) + 1);
        std::vsnprintf(out.data(), out.size(), fmt, ap2);
        out.resize(size_t(n));
    }
    va_end(ap2);
    return out;
}

void throw_error(const char* file, int line, const std::string& msg) {
    // Keep only the path below the source root (lib/core/x.cpp), which is what a user can find.
    const char* short_file = file;
    for (const char* top : {"/lib/", "/nn/", "/detectors/", "/apps/", "/tests/"}) {
        if (const char* p = std::strstr(file, top)) { short_file = p + 1; break; }
    }
    throw Error(msg + " [" + short_file + ":" + std::to_string(line) + "]");
}

}  // namespace lsf
