// The op table test (docs/DEVELOPING.md, ggml's op-count check), over the whole suite: every op of
// lib/ops/ops.def has its check in some test binary. Each test binary (LSF_TEST_BINARIES, built
// before this one) is run with --gtest_list_tests: GRADCHECK_TEST(op) shows as Gradcheck.op and
// GRADCHECK_BY_EQUIVALENCE_TEST(op) as GradcheckByEquivalence.op. That such a test really passes a
// float64 central-difference check through its op (or a backward through it, for equivalence) is
// the job of the fixtures in tests/test_util.h, and each runs as its own ctest test.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "lib/ops/op_table.h"

namespace {

std::vector<std::string> test_binaries() {
    std::vector<std::string> out;
    std::stringstream ss(LSF_TEST_BINARIES);
    for (std::string n; std::getline(ss, n, ',');)
        if (!n.empty()) out.push_back(std::string(LSF_TEST_BIN_DIR) + "/" + n);
    return out;
}

const char* suite_of(lsf::OpCheck c) { return c == lsf::OpCheck::gradcheck ? "Gradcheck" : "GradcheckByEquivalence"; }

// "Suite.name" of the checks a binary declares; false (with the output in *err) when it cannot list.
bool list_checks(const std::string& bin, std::set<std::string>* out, std::string* err) {
    const std::string cmd = "'" + bin + "' --gtest_list_tests --gtest_filter='Gradcheck.*:GradcheckByEquivalence.*' 2>&1";
    FILE* p = popen(cmd.c_str(), "r");
    if (!p) {
        *err = "cannot run " + bin;
        return false;
    }
    std::string text, suite;
    char buf[4096];
    while (std::fgets(buf, sizeof buf, p)) text += buf;
    const int status = pclose(p);
    if (status == -1 || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
        *err = bin + " --gtest_list_tests failed:\n" + text;
        return false;
    }
    std::stringstream ss(text);
    for (std::string line; std::getline(ss, line);) {
        if (line.empty()) continue;
        if (line[0] != ' ') suite = line.substr(0, line.find('.'));  // "Gradcheck."
        else out->insert(suite + "." + line.substr(2, line.find(' ', 2) - 2));
    }
    return true;
}

}  // namespace

TEST(OpTable, EveryListedOpIsCheckedInSomeTestBinary) {
    const std::vector<std::string> bins = test_binaries();
    ASSERT_GE(bins.size(), 5u) << "LSF_TEST_BINARIES lists too few binaries: " << LSF_TEST_BINARIES;
    std::map<std::string, std::vector<std::string>> where;  // "Suite.op" -> binaries
    for (const std::string& bin : bins) {
        std::set<std::string> checks;
        std::string err;
        ASSERT_TRUE(list_checks(bin, &checks, &err)) << err;
        for (const std::string& c : checks) where[c].push_back(bin.substr(bin.rfind('/') + 1));
    }
    ASSERT_GE(lsf::kNumOps, 40);
    std::set<std::string> listed;
    for (int i = 0; i < lsf::kNumOps; ++i) {
        const lsf::Op op = lsf::Op(i);
        const std::string key = std::string(suite_of(lsf::op_check(op))) + "." + lsf::op_name(op);
        listed.insert(key);
        const auto it = where.find(key);
        std::string bins_of;
        if (it != where.end())
            for (const std::string& b : it->second) bins_of += " " + b;
        // The table: op, how it is checked, and where.
        std::printf("  %-34s %-11s%s\n", lsf::op_name(op), lsf::op_check_name(lsf::op_check(op)),
                    bins_of.empty() ? " (none)" : bins_of.c_str());
        EXPECT_TRUE(it != where.end()) << "op '" << lsf::op_name(op) << "' (ops.def: "
                                       << lsf::op_check_name(lsf::op_check(op)) << ") has no "
                                       << (lsf::op_check(op) == lsf::OpCheck::gradcheck ? "GRADCHECK_TEST"
                                                                                         : "GRADCHECK_BY_EQUIVALENCE_TEST")
                                       << " in any of the " << bins.size() << " test binaries";
    }
    for (const auto& [key, b] : where)
        EXPECT_TRUE(listed.count(key)) << key << " (in " << b[0] << ") is not an op of its kind in lib/ops/ops.def";
}
