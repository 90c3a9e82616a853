// LSF_CHECK throws lsf::Error with the message and the source location.
#include <gtest/gtest.h>

#include "lib/core/check.h"

TEST(Check, ThrowsWithMessageAndLocation) {
    try {
        LSF_CHECK(1 + 1 == 3, "expected %d, got %s", 3, "two");
        FAIL() << "LSF_CHECK did not throw";
    } catch (const lsf::Error& e) {
        std::string w = e.what();
        EXPECT_NE(w.find("expected 3, got two"), std::string::npos) << w;
        EXPECT_NE(w.find("tests/core/test_check.cpp:"), std::string::npos) << w;
    }
    EXPECT_NO_THROW(LSF_CHECK(true, "never"));
}
