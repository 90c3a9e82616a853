// Always-on checks at API and shape boundaries (docs/DEVELOPING.md).
// LSF_CHECK(cond, fmt, ...) throws lsf::Error carrying file:line and a printf-style message;
// apps catch it and print it; tests use EXPECT_THROW(..., lsf::Error).
// LSF_DCHECK is the debug-only variant for hot-loop invariants.
#pragma once
#include <stdexcept>
#include <string>

namespace lsf {

class Error : public std::runtime_error {
public:
    explicit Error(const std::string& what) : std::runtime_error(what) {}
};

// printf-style formatting into a std::string.
std::string strprintf(const char* fmt, ...) __attribute__((format(printf, 1, 2)));

[[noreturn]] void throw_error(const char* file, int line, const std::string& msg);

}  // namespace lsf

#define LSF_CHECK(cond, ...)                                                   \
    do {                                                                       \
        if (!(cond)) ::lsf::throw_error(__FILE__, __LINE__, ::lsf::strprintf(__VA_ARGS__)); \
    } while (0)

#define LSF_FAIL(...) ::lsf::throw_error(__FILE__, __LINE__, ::lsf::strprintf(__VA_ARGS__))

#ifdef NDEBUG
#define LSF_DCHECK(cond, ...) do { (void)sizeof(cond); } while (0)
#else
#define LSF_DCHECK(cond, ...) LSF_CHECK(cond, __VA_ARGS__)
#endif
