// The op table as C++: `enum class Op` and its names and check kinds, generated from
// lib/ops/ops.def (X-macro, as ggml's op enum and its name table). record() (lib/autograd) takes an
// Op, so every recorded op is a line of ops.def. Header-only, standard library only: lib/autograd
// includes it without depending on the ops themselves.
#pragma once
#include <cstdint>
#include <cstring>

namespace lsf {

// How an op's backward is verified (ops.def explains both).
enum class OpCheck : uint8_t { gradcheck, equivalence };

enum class Op : uint16_t {
#define LSF_OP(name, check) name,
#include "lib/ops/ops.def"
#undef LSF_OP
};

inline constexpr const char* kOpNames[] = {
#define LSF_OP(name, check) #name,
#include "lib/ops/ops.def"
#undef LSF_OP
};
inline constexpr OpCheck kOpChecks[] = {
#define LSF_OP(name, check) OpCheck::check,
#include "lib/ops/ops.def"
#undef LSF_OP
};
inline constexpr int kNumOps = int(sizeof(kOpNames) / sizeof(kOpNames[0]));

constexpr const char* op_name(Op op) { return kOpNames[int(op)]; }
constexpr OpCheck op_check(Op op) { return kOpChecks[int(op)]; }
constexpr const char* op_check_name(OpCheck c) { return c == OpCheck::gradcheck ? "gradcheck" : "equivalence"; }

// The op called `name`; false when ops.def has no such line.
inline bool op_by_name(const char* name, Op* op) {
    for (int i = 0; i < kNumOps; ++i)
        if (std::strcmp(kOpNames[i], name) == 0) {
            *op = Op(i);
            return true;
        }
    return false;
}

}  // namespace lsf
