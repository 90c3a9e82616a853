// `lsf demo-train`: the end-to-end proof of the nn/ layer. Trains a small conv net
// (3 x [Conv2d + BatchNorm2d + ReLU], the BaseBEVBackbone block pattern, + a Linear head) to tell
// which quadrant of a noisy 16x16 image holds a Gaussian blob, with OpenPCDet's adam_onecycle and
// GRAD_NORM_CLIP 10, printing the falling loss; then repeats the run with an interruption half
// way (checkpoint, reload into a fresh model and optimizer, restore the data RNG, continue) and
// checks that it ends bit-identical to the uninterrupted run. Exit 0 only when the loss fell
// (final < half the first) and the resumed run matched.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>

#include "apps/cli.h"
#include "lib/core/rng.h"
#include "lib/ops/ops.h"
#include "nn/checkpoint.h"
#include "nn/layers.h"
#include "nn/optim/build.h"
#include "nn/param_store.h"

namespace {

using namespace lsf;
using namespace lsf::nn;

const char* kUsage =
    "usage: lsf demo-train [--steps N] [--batch N] [--lr X] [--seed N] [--out DIR] [--threads N]\n"
    "  Trains a small Conv2d+BatchNorm2d+ReLU net on generated blob images (4 classes: the blob's\n"
    "  quadrant) with adam_onecycle; repeats the run with a checkpoint/reload half way\n"
    "  (DIR/checkpoint_demo.ckpt) and checks that both runs end bit-identical.\n"
    "  --steps N   iterations (default 300)      --batch N  images per batch (default 32)\n"
    "  --lr X      OneCycle peak LR (default 0.01) --seed N  model and data seed (default 0)\n"
    "  --out DIR   output folder (default output/demo_train)\n";

constexpr int64_t kSize = 16;  // image side

// x (B, 1, 16, 16) f32: noise N(0, 0.3) plus a blob of sigma 1.5 centred in quadrant y (B) i64.
void make_batch(Rng& rng, int64_t B, Tensor& x, Tensor& y) {
    x = Tensor::empty({B, 1, kSize, kSize});
    y = Tensor::empty({B}, DType::i64);
    float* px = x.data<float>();
    for (int64_t b = 0; b < B; ++b) {
        const int64_t q = rng.integer(0, 3);
        const double cy = (q / 2) * 8 + rng.uniform(1.5, 6.5), cx = (q % 2) * 8 + rng.uniform(1.5, 6.5);
        for (int64_t i = 0; i < kSize; ++i)
            for (int64_t j = 0; j < kSize; ++j) {
                const double d2 = (double(i) - cy) * (double(i) - cy) + (double(j) - cx) * (double(j) - cx);
                px[(b * kSize + i) * kSize + j] = float(std::exp(-d2 / (2 * 1.5 * 1.5)) + rng.normal(0.0, 0.3));
            }
        y.data<int64_t>()[b] = q;
    }
}

// backbone: 16x16 -> 8x8 -> 4x4 with 8/16/16 channels; head: Linear(16*4*4 -> 4).
struct DemoNet : Module {
    std::shared_ptr<Sequential> backbone;
    std::shared_ptr<Linear> head;
    explicit DemoNet(Rng& rng) : Module("DemoNet") {
        backbone = register_module("backbone", std::make_shared<Sequential>());
        const int64_t ch[4] = {1, 8, 16, 16};
        const int strides[3] = {1, 2, 2};
        for (int i = 0; i < 3; ++i) {
            backbone->add(std::make_shared<Conv2d>(ch[i], ch[i + 1], 3, strides[i], 1, false, rng));
            backbone->add(std::make_shared<BatchNorm2d>(ch[i + 1]));
            backbone->add(std::make_shared<ReLU>());
        }
        head = register_module("head", std::make_shared<Linear>(16 * 4 * 4, 4, true, rng));
    }
    Tensor forward(const Tensor& x) {  // (B, 1, 16, 16) -> logits (B, 4)
        Tensor f = backbone->forward(x);
        return head->forward(reshape(f, {f.size(0), -1}));
    }
};

double accuracy(const Tensor& logits, const Tensor& y) {
    Tensor pred = argmax(logits, 1);
    int64_t ok = 0;
    for (int64_t i = 0; i < y.numel(); ++i) ok += pred.data<int64_t>()[i] == y.data<int64_t>()[i];
    return double(ok) / double(y.numel());
}

// One training run: model, arena, optimizer, schedule and the data stream.
struct Run {
    Rng init_rng;  // declared first: initialises net
    DemoNet net;
    ParamStore store;
    std::unique_ptr<Optimizer> opt;
    std::unique_ptr<LrSchedule> sched;
    Rng data_rng;
    Run(uint64_t init_seed, uint64_t data_seed, const OptimizationConfig& cfg, int64_t steps)
        : init_rng(init_seed),
          net(init_rng),
          store(net),
          opt(build_optimizer(store, cfg)),
          sched(build_scheduler(cfg, steps)),
          data_rng(Rng::from_stream(data_seed, 1)) {}
};

// Iterations [from, to) as OpenPCDet's train_one_epoch: schedule, forward, backward, clip, step.
// Returns the running mean of the loss; first_loss gets the loss of iteration `from`.
double train_range(Run& r, int64_t from, int64_t to, int64_t steps, int64_t B, double clip, double& first_loss) {
    app::Progress bar("train", to - from);
    double avg = 0;
    for (int64_t it = from; it < to; ++it) {
        r.sched->step(it, *r.opt);
        Tensor x, y;
        make_batch(r.data_rng, B, x, y);
        r.net.train();
        r.store.zero_grad();
        Tensor loss = mean(cross_entropy(r.net.forward(x), y));
        backward(loss);
        const double gnorm = clip_grad_norm(r.store, clip);
        r.opt->step();
        const double l = loss.item();
        if (it == from) first_loss = avg = l;
        avg = 0.9 * avg + 0.1 * l;
        bar.update(it - from + 1, strprintf("loss %.4f  lr %.2e  grad %.2f", avg, r.opt->lr(), gnorm));
        if ((it + 1) % std::max<int64_t>(1, steps / 10) == 0)
            std::printf("  it %5lld  loss %.4f  lr %.3e  beta1 %.4f\n", (long long)(it + 1), avg, r.opt->lr(),
                        r.opt->momentum());
    }
    bar.finish(strprintf("loss %.4f", avg));
    return avg;
}

Tensor eval_logits(DemoNet& net, const Tensor& x) {
    NoGradGuard ng;
    net.eval();
    return net.forward(x);
}

int run_demo_train(int argc, char** argv) {
    app::Args a(argc, argv, {"--steps", "--batch", "--lr", "--seed", "--out", "--threads"}, {"--help"});
    if (a.has("--help")) return std::printf("%s", kUsage), 0;
    app::set_threads(a);
    const int64_t steps = a.integer("--steps", 300, 4, 100000000), B = a.integer("--batch", 32, 2, 1000000);
    const uint64_t seed = uint64_t(a.integer("--seed", 0, 0, INT64_MAX));
    const std::string out = a.str("--out", "output/demo_train");
    OptimizationConfig cfg;  // OpenPCDet defaults: adam_onecycle, WEIGHT_DECAY 0.01, MOMS, DIV 10, PCT 0.4
    cfg.lr = a.positive("--lr", 0.01, 1e6);
    cfg.num_epochs = 1;
    Tensor val_x, val_y;
    Rng val_rng = Rng::from_stream(seed, 2);
    make_batch(val_rng, 256, val_x, val_y);

    // 1. Train straight through.
    Run full(seed, seed, cfg, steps);
    std::printf("demo-train: %lld parameters, %lld steps of batch %lld, adam_onecycle LR %g\n",
                (long long)full.store.num_parameters(), (long long)steps, (long long)B, cfg.lr);
    double first = 0, ignored = 0;
    const double last = train_range(full, 0, steps, steps, B, cfg.grad_norm_clip, first);
    Tensor logits = eval_logits(full.net, val_x);
    std::printf("demo-train: loss %.4f -> %.4f (running mean), held-out accuracy %.1f%% (chance 25%%)\n", first, last,
                100 * accuracy(logits, val_y));

    // 2. The same run interrupted half way: checkpoint, reload into a fresh model (other init)
    //    and optimizer, restore the data RNG, continue. It must end bit-identical to run 1.
    std::filesystem::create_directories(out);
    const std::string ckpt = out + "/checkpoint_demo.ckpt";
    const int64_t half = steps / 2;
    {
        Run part(seed, seed, cfg, steps);
        std::printf("demo-train: resume check: %lld steps, checkpoint, reload, %lld more\n", (long long)half,
                    (long long)(steps - half));
        train_range(part, 0, half, steps, B, cfg.grad_norm_clip, ignored);
        TrainState st;
        st.epoch = 0;
        st.it = half;
        st.rngs = {{"data", part.data_rng.state()}};
        st.config = strprintf("demo-train --steps %lld --batch %lld --lr %g --seed %llu\n", (long long)steps,
                              (long long)B, cfg.lr, (unsigned long long)seed);
        save_checkpoint(ckpt, part.net, part.opt.get(), st);
    }
    Run resumed(seed + 12345, seed + 999, cfg, steps);
    TrainState got = load_checkpoint(ckpt, resumed.net, resumed.opt.get());
    LSF_CHECK(got.find_rng("data"), "demo-train: %s has no data RNG state", ckpt.c_str());
    resumed.data_rng.set_state(*got.find_rng("data"));
    train_range(resumed, got.it, steps, steps, B, cfg.grad_norm_clip, ignored);
    const bool same_weights =
        std::memcmp(full.store.data(), resumed.store.data(), size_t(full.store.arena_size()) * sizeof(float)) == 0;
    Tensor logits2 = eval_logits(resumed.net, val_x);
    const bool same_logits = std::memcmp(logits.raw(), logits2.raw(), logits.nbytes()) == 0;
    std::printf("demo-train: checkpoint %s (%ju bytes); resumed run vs uninterrupted run: %s\n", ckpt.c_str(),
                (uintmax_t)std::filesystem::file_size(ckpt),
                same_weights && same_logits ? "bit-identical weights and logits" : "MISMATCH");
    if (!(same_weights && same_logits) || !(last < 0.5 * first)) {
        std::fprintf(stderr, "demo-train: FAILED (%s)\n", same_weights ? "the loss did not halve" : "resume mismatch");
        return 1;
    }
    return 0;
}

}  // namespace

LSF_COMMAND("demo-train", "train a small conv net on generated blobs (nn/ end-to-end check)", run_demo_train);
