// `lsf bench detector --lsf` (docs/lsf.md, docs/performance.md): the plain training step, the LSF
// stage-1 step (CBS over the candidates, no teacher) and the stage-2 step (CBS, frozen teacher,
// shared ROIs, FCA + GERA) on the same frame from the same initial weights, each split into data,
// selection, teacher, student forward and backward + update; min and median over reps.
#pragma once
#include <string>

#include "detectors/config/schema.h"

namespace lsf::app {

// candidates: comma-separated ("64,32,16^"); frame: index into root's training frames.
int run_lsf_bench(const det::DetectorConfig& cfg, const std::string& root, const std::string& what, int64_t frame,
                  int reps, const std::string& candidates);

}  // namespace lsf::app
