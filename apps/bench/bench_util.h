// Measurement helpers shared by `lsf bench sparse` and `lsf bench detector`: min and median of
// repeated timings, the process's memory lines, the same-run oneDNN 3x3-conv rate that
// dense ceilings are computed from, and a small flat JSON report written atomically. The FMA peak
// calibration is apps/bench/fma_peak.h; the wall clock is lib/core/clock.h (now_s).
#pragma once
#include <string>
#include <utility>
#include <vector>

#include "lib/core/clock.h"

namespace lsf::bench {

double min_of(std::vector<double> v);     // 0 for an empty list
double median_of(std::vector<double> v);  // the upper median; 0 for an empty list

// The best (minimum) wall time in seconds of `reps` calls of run() after two warm-up calls.
template <class F>
double best_seconds(int reps, F run) {
    std::vector<double> t;
    for (int it = 0; it < reps + 2; ++it) {
        const double t0 = now_s();
        run();
        if (it >= 2) t.push_back(now_s() - t0);
    }
    return min_of(t);
}

double status_mb(const char* field);  // a memory line of /proc/self/status ("VmRSS:", "VmHWM:") in MB
inline double peak_rss_mb() { return status_mb("VmHWM:"); }  // VmHWM of this process

// oneDNN fp32 conv 3x3 pad 1, 128 -> 128 channels at 200 x 176 (BaseBEVBackbone's block 1), best
// of `reps` after two warm-ups: GFLOP/s. 0 without oneDNN.
double onednn_conv_gflops(int reps);

// A flat JSON report: {"key": value, ..., "layers": [{...}, ...]}.
class Report {
public:
    void begin() { s_ = "{"; first_ = true; }
    void kv(const std::string& k, double v);
    void kv(const std::string& k, const std::string& v);
    void begin_array(const std::string& k);
    void item(const std::vector<std::pair<std::string, double>>& fields);
    void end_array();
    void write(const std::string& path) const;  // atomically (write_file_atomic, lib/io/io_util.h)

private:
    void sep();
    std::string s_;
    bool first_ = true, first_item_ = true;
};

}  // namespace lsf::bench
