// Reading a training run's outputs in tests: metrics.csv without its wall-clock column (so two runs
// can be compared byte for byte), one of its columns as numbers, and a checkpoint's tensors as raw
// bytes by name (exact equality of two checkpoints).
#pragma once
#include <algorithm>
#include <cstdint>
#include <map>
#include <sstream>
#include <string>
#include <vector>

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

}  // namespace lsf::test
