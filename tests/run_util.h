// Reading a training run's outputs in tests: metrics.csv without its wall-clock column (so two runs
// can be compared byte for byte), one of its columns as numbers, a checkpoint's tensors as raw
// bytes by name (exact equality of two checkpoints), and the exact-resume check of a training.
#pragma once
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "detectors/train_utils/train_utils.h"
#include "lib/io/io_util.h"
#include "nn/checkpoint.h"

namespace lsf::test {

// metrics.csv as rows of cells with the timing column ("seconds") removed.
inline std::vector<std::vector<std::string>> metrics_without_time(const std::string& path) {
    std::vector<std::vector<std::string>> rows;
    int drop = -1;
    for (const std::string& l : split_lines(read_file_text(path))) {
        std::vector<std::string> c;
        std::stringstream ss(l);
        for (std::string x; std::getline(ss, x, ',');) c.push_back(x);
        if (rows.empty())
            for (size_t i = 0; i < c.size(); ++i)
                if (c[i] == "seconds") drop = int(i);
        if (drop >= 0 && size_t(drop) < c.size()) c.erase(c.begin() + drop);
        rows.push_back(c);
    }
    return rows;
}

// Column `name` of metrics.csv as numbers (empty when the file or the column is missing).
inline std::vector<double> metrics_column(const std::string& path, const std::string& name) {
    const auto rows = metrics_without_time(path);
    std::vector<double> v;
    if (rows.empty()) return v;
    const auto it = std::find(rows[0].begin(), rows[0].end(), name);
    if (it == rows[0].end()) return v;
    const size_t k = size_t(it - rows[0].begin());
    for (size_t r = 1; r < rows.size(); ++r) v.push_back(std::stod(rows[r].at(k)));
    return v;
}

// Every tensor record of a checkpoint, name -> raw bytes.
inline std::map<std::string, std::vector<uint8_t>> checkpoint_records(const std::string& ckpt) {
    std::map<std::string, std::vector<uint8_t>> m;
    for (const auto& t : nn::checkpoint_read(ckpt).tensors) {
        const uint8_t* p = static_cast<const uint8_t*>(t.tensor.raw());
        m[t.name] = std::vector<uint8_t>(p, p + t.tensor.numel() * dtype_size(t.tensor.dtype()));
    }
    return m;
}

// Trains `c` with `o` straight into FULL and, into CUT, stops after `stop_at` iterations and resumes
// there: both end at `total` iterations with the same last checkpoint (bytes) and the same
// metrics.csv (without time). Returns the full run's checkpoint records, for the caller's checks of
// what the step saved.
inline std::map<std::string, std::vector<uint8_t>> expect_exact_resume(const det::DetectorConfig& c,
                                                                      det::TrainOptions o, const std::string& full,
                                                                      const std::string& cut, int64_t stop_at,
                                                                      int64_t total) {
    o.out_dir = full;
    o.max_iters = -1;
    o.resume = false;
    const det::TrainResult straight = det::train_model(c, o);
    EXPECT_EQ(straight.iterations, total);
    o.out_dir = cut;
    o.max_iters = stop_at;
    det::train_model(c, o);
    o.max_iters = -1;
    o.resume = true;
    const det::TrainResult resumed = det::train_model(c, o);
    EXPECT_EQ(resumed.iterations, total);
    EXPECT_EQ(read_file_text(straight.last_checkpoint), read_file_text(resumed.last_checkpoint));
    EXPECT_EQ(metrics_without_time(full + "/metrics.csv"), metrics_without_time(cut + "/metrics.csv"));
    return checkpoint_records(straight.last_checkpoint);
}

}  // namespace lsf::test
