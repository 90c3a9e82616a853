// After the jobs: read every evaluation of a plan (DIR/eval/ROW/seedS/DOMAIN/eval.json) and write
// DIR/tables.md, DIR/tables.json, DIR/bars.png and, when a domain has beam variants, DIR/fig4.png.
#pragma once
#include <string>

#include "apps/experiment/scheduler.h"
#include "apps/experiment/tables.h"

namespace lsf::exp {

// The evaluations that exist (a missing one leaves its cell empty; an unreadable one is an error).
Results collect_results(const Plan& p, const RunOptions& o);

// Writes the four outputs; returns the tables.
Tables write_reports(const Plan& p, const RunOptions& o, const Results& r);

}  // namespace lsf::exp
