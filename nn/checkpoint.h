// Checkpoints: one binary file holding named tensors (model_state, optimizer_state), the schedule
// step, the epoch, RNG states and the config text (format: docs/checkpoint.md). Written to
// NAME.tmp.PID, fsync'ed and renamed, so a crash never leaves a half-written checkpoint under the
// real name. The reader checks magic, version, size, a CRC-32 per record, every length and shape,
// and the loaders check the names and shapes against the model/optimizer before changing anything;
// every error names the file and, where it applies, the byte offset. A model or optimizer state
// holding NaN / Inf is never written and never loaded (find_non_finite). Mirrors OpenPCDet's
// {model_state, optimizer_state, epoch, it} dict plus what resuming needs (docs/checkpoint.md, OpenPCDet#586).
#pragma once
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "lib/core/rng.h"
#include "nn/module.h"
#include "nn/optim/optimizer.h"

namespace lsf::nn {

constexpr uint32_t kCheckpointVersion = 1;

// The file's content, generic: named tensors (f32/f64/i32/i64/u8, any shape) and named texts.
struct CheckpointData {
    std::vector<NamedTensor> tensors;
    std::vector<std::pair<std::string, std::string>> texts;
    const Tensor* find_tensor(const std::string& name) const;
    const std::string* find_text(const std::string& name) const;
};

void checkpoint_write(const std::string& path, const CheckpointData& data);  // atomic
CheckpointData checkpoint_read(const std::string& path);                     // validated
// The same validation on bytes already in memory; `path` only names the source in errors.
CheckpointData checkpoint_parse(const std::vector<uint8_t>& bytes, const std::string& path);

// What a training run needs besides the weights to resume exactly.
struct TrainState {
    int64_t epoch = 0;                                   // epochs completed
    int64_t it = 0;                                      // accumulated iterations = the LR schedule step
    std::vector<std::pair<std::string, RngState>> rngs;  // e.g. {"sampler", rng.state()}
    std::string config;                                  // the resolved config text
    std::vector<NamedTensor> extra;                      // a trainer's own state (e.g. LSF selection counts)
    const RngState* find_rng(const std::string& name) const;
};

// Entries: "model_state/<key>", "optimizer_state/<key>" (when opt), "epoch", "it", "rng/<name>",
// "extra/<name>" (none when extra is empty), text "config".
void save_checkpoint(const std::string& path, const Module& model, const Optimizer* opt, const TrainState& state);
// Strict: the model's state_dict and the file's model_state must have the same names, dtypes and
// shapes (and the same for the optimizer when opt is given). Nothing is modified unless all match.
TrainState load_checkpoint(const std::string& path, Module& model, Optimizer* opt);
// Weights only (OpenPCDet --pretrained_model / --ckpt for testing). strict = false loads the
// matching names and returns the names that were skipped (missing, unexpected or mis-shaped).
std::vector<std::string> load_model_state(const std::string& path, Module& model, bool strict = true);
// The same from a checkpoint already read (`path` only names it in errors).
std::vector<std::string> load_model_state(const CheckpointData& data, const std::string& path, Module& model,
                                          bool strict = true);

// The in-memory form of load_model_state (weight import from any source, e.g. a converted
// PyTorch dump): `what` names the source in errors.
std::vector<std::string> load_state_dict(Module& model, const std::vector<NamedTensor>& state, bool strict,
                                         const std::string& what);

// Float tensors holding NaN / Inf: the name of the first such tensor and the count of its
// non-finite values (name empty when every value is finite). save_checkpoint refuses to write such
// a model or optimizer state, and every loader refuses to load one, naming the tensor.
struct NonFiniteReport {
    std::string name;
    int64_t count = 0;
    int64_t tensors = 0;  // how many tensors hold non-finite values
    bool any() const { return tensors > 0; }
    std::string str() const;  // "'backbone.bn.running_var' holds 16 non-finite values (NaN/Inf) (+2 more tensors)"
};
NonFiniteReport find_non_finite(const std::vector<NamedTensor>& tensors);

// CRC-32 (IEEE 802.3, reflected 0xEDB88320; zlib's crc32): crc32_update(0, ...) starts, chains.
uint32_t crc32_update(uint32_t crc, const void* data, size_t n);

}  // namespace lsf::nn
