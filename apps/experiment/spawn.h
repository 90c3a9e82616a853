// Running one `lsf` sub-command as a child process (posix_spawn, argv as given: no shell, no string
// building), its stdout + stderr streamed to our stdout and appended to its log file.
#pragma once
#include "apps/experiment/scheduler.h"

namespace lsf::exp {

// The exit code of the child, 128 + signal when it was killed; throws when it cannot be started.
int spawn_and_wait(const Command& c);

// The path of the running binary (/proc/self/exe): the experiment runs its sibling sub-commands.
std::string self_exe();

}  // namespace lsf::exp
