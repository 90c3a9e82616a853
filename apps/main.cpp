// lsf — the one command-line program. Sub-commands register themselves (apps/cli.h);
// this file only dispatches: `lsf NAME ...` or `lsf FAMILY NAME ...` (e.g. `lsf bench ops`).
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <string>

#include "apps/cli.h"
#include "lib/core/check.h"

using lsf::app::Command;
using lsf::app::command_table;

static void print_help(const std::string& family) {
    std::vector<Command> cmds = command_table();
    std::sort(cmds.begin(), cmds.end(), [](const Command& a, const Command& b) { return a.name < b.name; });
    if (family.empty()) {
        std::printf("lsf %s — CPU LiDAR 3D object detection (SECOND, SECOND-IoU, PV-RCNN, LSF)\n\n", LSF_VERSION);
        std::printf("usage: lsf COMMAND [options]     (lsf COMMAND --help for its options)\n\ncommands:\n");
    } else {
        std::printf("usage: lsf %s NAME [options]\n\n", family.c_str());
    }
    for (const Command& c : cmds) {
        bool two_word = c.name.find(' ') != std::string::npos;
        if (family.empty() || c.name.rfind(family + " ", 0) == 0)
            if (!family.empty() || !two_word || c.name.rfind("bench ", 0) == 0)
                std::printf("  %-18s %s\n", c.name.c_str(), c.summary.c_str());
    }
}

int main(int argc, char** argv) {
    if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h") ||
        !std::strcmp(argv[1], "help")) {
        print_help("");
        return argc < 2 ? 1 : 0;
    }
    if (!std::strcmp(argv[1], "--version")) {
        std::printf("lsf %s\n", LSF_VERSION);
        return 0;
    }
    std::string name = argv[1];
    int skip = 1;
    bool is_family = false;
    for (const Command& c : command_table()) is_family |= c.name.rfind(name + " ", 0) == 0;
    if (is_family) {
        if (argc < 3 || argv[2][0] == '-') {
            print_help(name);
            return argc < 3 ? 1 : 0;
        }
        name += std::string(" ") + argv[2];
        skip = 2;
    }
    for (const Command& c : command_table()) {
        if (c.name != name) continue;
        try {
            // argv[0] of the sub-command is its name, e.g. "bench ops".
            std::vector<char*> sub(argv + skip, argv + argc);
            std::string n = c.name;
            sub[0] = n.data();
            return c.run(int(sub.size()), sub.data());
        } catch (const std::exception& e) {
            std::fprintf(stderr, "lsf %s: error: %s\n", c.name.c_str(), e.what());
            return 2;
        }
    }
    std::fprintf(stderr, "lsf: unknown command '%s' (lsf --help lists them)\n", name.c_str());
    return 2;
}
