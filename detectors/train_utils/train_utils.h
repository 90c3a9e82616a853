// The training loop (OpenPCDet tools/train.py + tools/train_utils/train_utils.py): epochs over a
// seeded shuffle, batches of DetectionDataset items, the configured optimizer and LR schedule
// (nn/optim/build.h: adam_onecycle = Adam + true weight decay + OneCycle), gradient-norm clipping,
// one checkpoint per epoch (atomic, the newest `keep_last` kept) that carries the weights, the
// optimizer, epoch, iteration, every RNG stream and the resolved config, so `resume` continues
// exactly; divergence (a NaN, Inf or exploding loss before the step, NaN / Inf weights or BatchNorm
// buffers after it: divergence.h) throws DivergedError, so no checkpoint holds a non-finite value.
// A metrics CSV gets one row per iteration. Progress is reported through a callback. What one
// iteration computes is a TrainStep (train_step.h): plain training by default, LSF's through `step`.
// The caller holds the run folder's lock (lib/io/run_folder.h FolderLock; `lsf train` takes it
// before it opens train.log); a fresh run refuses a folder that holds an earlier run's checkpoints
// or metrics unless told to overwrite them; a run cut short by max_iters ends with a checkpoint;
// resume falls back past damaged checkpoints and trims metrics.csv to the resumed iteration
// (docs/reliability.md).
#pragma once
#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "detectors/config/schema.h"
#include "detectors/train_utils/train_step.h"

namespace lsf::det {

struct TrainOptions {
    std::string data_root;       // a KITTI-format root
    std::string out_dir;         // <out>/ckpt/checkpoint_epoch_N.lsf, <out>/metrics.csv, <out>/<tag>.yaml
    int epochs = -1;             // -1: OPTIMIZATION.NUM_EPOCHS
    int batch_size = -1;         // -1: OPTIMIZATION.BATCH_SIZE_PER_GPU
    uint64_t seed = 666;         // weights, data order, augmentation, ROI sampling
    bool resume = false;         // continue from the newest checkpoint in out_dir/ckpt
    int keep_last = 5;           // max_ckpt_save_num
    int64_t max_iters = -1;      // stop after this many iterations in total (smoke runs); -1 = all
    bool overwrite = false;      // a fresh run may delete an earlier run's checkpoints and metrics
    std::string resume_from;     // resume: this checkpoint ("" = resume_checkpoint(out_dir/ckpt))
    std::function<void(const std::string&)> on_note;  // warnings and notes ("" = stderr)
    std::string pretrained_model;  // initial weights (OpenPCDet --pretrained_model): non-strict, before resume
    std::function<void(const std::vector<std::string>&)> on_pretrained;  // the names it did not load
    StepFactory step;            // empty: PlainStep
};

struct IterReport {  // one optimisation step
    int epoch = 0, num_epochs = 0;
    int64_t iter_in_epoch = 0, iters_per_epoch = 0, total_iter = 0;
    double lr = 0, grad_norm = 0, seconds = 0;  // seconds: data + forward + backward + step
    std::vector<std::pair<std::string, double>> terms;  // the loss terms, then the step's side metrics
};

struct TrainResult {
    int start_epoch = 0;  // epochs already done when the run started (--resume), 0 otherwise
    int num_epochs = 0;   // the schedule's NUM_EPOCHS
    int epochs_done = 0;
    int64_t iterations = 0;
    std::string last_checkpoint;
    double last_loss = 0;
};

// Trains cfg on opts.data_root. on_iter (optional) is called after every step; on_epoch after each
// saved checkpoint with its path.
TrainResult train_model(const DetectorConfig& cfg, const TrainOptions& opts,
                        const std::function<void(const IterReport&)>& on_iter = {},
                        const std::function<void(int epoch, const std::string& ckpt)>& on_epoch = {});

// Checkpoint names: checkpoint_epoch_N.lsf after epoch N, and checkpoint_epoch_N_iter_I.lsf when a
// run stopped (max_iters) inside epoch N after I iterations in total. Newest first.
std::vector<std::string> list_checkpoints(const std::string& ckpt_dir);
// The newest checkpoint in dir ("" if none).
std::string latest_checkpoint(const std::string& ckpt_dir);
// The newest checkpoint that reads back valid (size, CRCs, records); every newer one that does not
// is added to `damaged` as "PATH: reason". "" if none is valid.
std::string resume_checkpoint(const std::string& ckpt_dir, std::vector<std::string>* damaged);

}  // namespace lsf::det
