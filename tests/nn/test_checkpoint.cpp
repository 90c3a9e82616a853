// Checkpoint file: exact round trip of model, optimizer and training state (and an identical next
// step after resuming), atomic replacement, and rejection with a clear message of every
// truncation, every single-byte corruption, bad magic/version, trailing bytes and every kind of
// mismatch (missing, unexpected, wrong shape) — without modifying the model.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <dirent.h>
#include <cstdio>
#include <cstring>
#include <fstream>

#include "lib/ops/ops.h"
#include "nn/checkpoint.h"
#include "nn/layers.h"
#include "tests/test_util.h"
#include "nn/param_store.h"

using namespace lsf;
using namespace lsf::nn;

namespace {
std::string temp_dir() {
    static std::string d = [] {
        std::string t = "/tmp/lsf_test_nn_ckpt." + std::to_string(getpid());
        mkdir(t.c_str(), 0755);
        return t;
    }();
    return d;
}

// Removes the temporary folder after the last test.
struct TempDirCleanup : ::testing::Environment {
    void TearDown() override {
        if (DIR* d = opendir(temp_dir().c_str())) {
            while (dirent* e = readdir(d))
                if (e->d_name[0] != '.') std::remove((temp_dir() + "/" + e->d_name).c_str());
            closedir(d);
        }
        rmdir(temp_dir().c_str());
    }
};
[[maybe_unused]] ::testing::Environment* const cleanup = ::testing::AddGlobalTestEnvironment(new TempDirCleanup);

std::shared_ptr<Sequential> small_model(uint64_t seed, int64_t hidden = 6) {
    Rng rng(seed);
    return std::make_shared<Sequential>(std::vector<std::shared_ptr<Layer>>{
        std::make_shared<Linear>(3, hidden, true, rng), std::make_shared<BatchNorm1d>(hidden), std::make_shared<ReLU>(),
        std::make_shared<Linear>(hidden, 2, true, rng)});
}

// A few real training steps so the optimizer state and BN buffers are non-trivial.
void train_steps(Sequential& model, ParamStore& store, Optimizer& opt, int steps) {
    Tensor x = Tensor::from_vector<float>({1, 2, 3, -1, 0, 2, 0.5f, -2, 1, 3, 1, -1}, {4, 3});
    for (int i = 0; i < steps; ++i) {
        store.zero_grad();
        Tensor y = model.forward(x);
        backward(sum(mul(y, y)));
        opt.step();
    }
}

std::vector<uint8_t> read_bytes(const std::string& p) {
    std::ifstream f(p, std::ios::binary);
    return std::vector<uint8_t>((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}
void write_bytes(const std::string& p, const std::vector<uint8_t>& b) {
    std::ofstream f(p, std::ios::binary);
    f.write(reinterpret_cast<const char*>(b.data()), std::streamsize(b.size()));
}

using lsf::test::error_of;
}  // namespace

TEST(Checkpoint, Crc32KnownVector) {
    EXPECT_EQ(crc32_update(0, "123456789", 9), 0xCBF43926u);  // the CRC-32/ISO-HDLC check value
    uint32_t part = crc32_update(crc32_update(0, "1234", 4), "56789", 5);
    EXPECT_EQ(part, 0xCBF43926u);
    EXPECT_EQ(crc32_update(0, "", 0), 0u);
}

TEST(Checkpoint, RoundTripIsExactAndResumesIdentically) {
    auto a = small_model(1);
    ParamStore sa(*a);
    Adam oa(sa, 0.01);
    train_steps(*a, sa, oa, 3);
    Rng sampler(77);
    sampler.next_u64();
    TrainState st;
    st.epoch = 4;
    st.it = 123;
    st.rngs = {{"sampler", sampler.state()}};
    st.config = "OPTIMIZATION:\n  LR: 0.003\n";
    const std::string path = temp_dir() + "/round.ckpt";
    save_checkpoint(path, *a, &oa, st);

    auto b = small_model(2);  // different initial weights
    ParamStore sb(*b);
    Adam ob(sb, 0.01);
    TrainState got = load_checkpoint(path, *b, &ob);
    EXPECT_EQ(got.epoch, 4);
    EXPECT_EQ(got.it, 123);
    ASSERT_NE(got.find_rng("sampler"), nullptr);
    EXPECT_EQ(*got.find_rng("sampler"), sampler.state());
    EXPECT_EQ(got.config, st.config);
    EXPECT_EQ(ob.steps_taken(), 3);
    std::vector<NamedTensor> da = a->state_dict(), db = b->state_dict();
    ASSERT_EQ(da.size(), db.size());
    for (size_t i = 0; i < da.size(); ++i) {
        EXPECT_EQ(da[i].name, db[i].name);
        EXPECT_EQ(std::memcmp(da[i].tensor.raw(), db[i].tensor.raw(), da[i].tensor.nbytes()), 0) << da[i].name;
    }
    EXPECT_NO_THROW(sb.check_attached());  // loading copied into the arena, views intact
    // Resuming: one more step on both gives bit-identical parameters.
    train_steps(*a, sa, oa, 1);
    train_steps(*b, sb, ob, 1);
    for (size_t i = 0; i < da.size(); ++i)
        EXPECT_EQ(std::memcmp(da[i].tensor.raw(), db[i].tensor.raw(), da[i].tensor.nbytes()), 0) << da[i].name;
    // Weights-only load, and a file saved without optimizer state.
    const std::string p2 = temp_dir() + "/weights.ckpt";
    save_checkpoint(p2, *a, nullptr, TrainState{});
    auto c = small_model(3);
    EXPECT_TRUE(load_model_state(p2, *c).empty());
    std::string msg = error_of([&] { load_checkpoint(p2, *b, &ob); });
    EXPECT_NE(msg.find("no optimizer_state"), std::string::npos) << msg;
}

TEST(Checkpoint, WriteIsAtomicReplace) {
    const std::string path = temp_dir() + "/atomic.ckpt";
    auto a = small_model(1);
    save_checkpoint(path, *a, nullptr, TrainState{});
    auto b = small_model(5, 7);
    save_checkpoint(path, *b, nullptr, TrainState{});  // replaces
    auto c = small_model(6, 7);
    EXPECT_TRUE(load_model_state(path, *c).empty());
    DIR* d = opendir(temp_dir().c_str());
    ASSERT_NE(d, nullptr);
    while (dirent* e = readdir(d)) EXPECT_EQ(std::string(e->d_name).find(".tmp."), std::string::npos) << e->d_name;
    closedir(d);
    std::string msg = error_of([&] { save_checkpoint("/nonexistent_dir/x.ckpt", *a, nullptr, TrainState{}); });
    EXPECT_NE(msg.find("/nonexistent_dir/x.ckpt"), std::string::npos) << msg;
}

TEST(Checkpoint, EveryTruncationAndByteFlipIsRejected) {
    auto a = small_model(1, 2);
    const std::string good = temp_dir() + "/good.ckpt", bad = temp_dir() + "/bad.ckpt";
    TrainState st;
    st.config = "x";
    save_checkpoint(good, *a, nullptr, st);
    const std::vector<uint8_t> bytes = read_bytes(good);
    ASSERT_GT(bytes.size(), 200u);
    auto b = small_model(9, 2);
    const std::vector<float> before = b->state_dict()[0].tensor.to_vector<float>();
    // Exhaustive, in memory (the same validation as checkpoint_read): every prefix, every byte.
    for (size_t n = 0; n < bytes.size(); ++n) {
        std::string msg =
            error_of([&] { checkpoint_parse(std::vector<uint8_t>(bytes.begin(), bytes.begin() + long(n)), bad); });
        ASSERT_NE(msg.find(bad), std::string::npos) << "truncated to " << n << ": " << msg;
        if (n >= 32) {
            ASSERT_NE(msg.find("truncated"), std::string::npos) << msg;
        }
    }
    for (size_t i = 0; i < bytes.size(); ++i) {
        std::vector<uint8_t> c = bytes;
        c[i] ^= 0x10;
        std::string msg = error_of([&] { checkpoint_parse(c, bad); });
        ASSERT_NE(msg.find(bad), std::string::npos) << "byte " << i << " flipped: not rejected (" << msg << ")";
    }
    // Through the file-based loader: rejected and the model is left untouched.
    for (size_t cut : {size_t(10), size_t(100), bytes.size() - 1}) {
        write_bytes(bad, std::vector<uint8_t>(bytes.begin(), bytes.begin() + long(cut)));
        EXPECT_NE(error_of([&] { load_model_state(bad, *b); }).find(bad), std::string::npos);
    }
    EXPECT_EQ(b->state_dict()[0].tensor.to_vector<float>(), before);  // never modified
    // Messages for the main cases.
    std::vector<uint8_t> c = bytes;
    c[0] = 'X';
    write_bytes(bad, c);
    EXPECT_NE(error_of([&] { checkpoint_read(bad); }).find("bad magic at byte 0"), std::string::npos);
    c = bytes;
    c[200] ^= 1;  // inside a record
    write_bytes(bad, c);
    std::string msg = error_of([&] { checkpoint_read(bad); });
    EXPECT_NE(msg.find("checksum mismatch in record"), std::string::npos) << msg;
    EXPECT_NE(msg.find("bytes "), std::string::npos) << msg;
    c = bytes;
    c[8] = 2;  // version 2 with a valid header checksum
    uint32_t crc = crc32_update(0, c.data(), 24);
    std::memcpy(c.data() + 24, &crc, 4);
    write_bytes(bad, c);
    msg = error_of([&] { checkpoint_read(bad); });
    EXPECT_NE(msg.find("format version 2"), std::string::npos) << msg;
    c = bytes;
    c.push_back(0);
    write_bytes(bad, c);
    msg = error_of([&] { checkpoint_read(bad); });
    EXPECT_NE(msg.find("1 unexpected bytes after byte"), std::string::npos) << msg;
    write_bytes(bad, std::vector<uint8_t>(bytes.begin(), bytes.end() - 10));
    msg = error_of([&] { checkpoint_read(bad); });
    EXPECT_NE(msg.find("truncated: the header says " + std::to_string(bytes.size()) + " bytes, the file ends at byte " +
                       std::to_string(bytes.size() - 10)),
              std::string::npos)
        << msg;
    msg = error_of([&] { checkpoint_read(temp_dir() + "/missing.ckpt"); });
    EXPECT_NE(msg.find("cannot open"), std::string::npos) << msg;
}

TEST(Checkpoint, MismatchesAreNamed) {
    const std::string path = temp_dir() + "/mismatch.ckpt";
    auto a = small_model(1, 6);
    save_checkpoint(path, *a, nullptr, TrainState{});
    auto wider = small_model(2, 8);  // same names, other shapes
    std::string msg = error_of([&] { load_model_state(path, *wider); });
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    EXPECT_NE(msg.find("'0.weight' is f32(6, 3) in the file, f32(8, 3) in the model"), std::string::npos) << msg;
    Rng rng(3);
    Sequential other({std::make_shared<Linear>(3, 6, true, rng), std::make_shared<ReLU>(),
                      std::make_shared<Linear>(6, 2, true, rng)});  // no BN: the file has unexpected names
    msg = error_of([&] { load_model_state(path, other); });
    EXPECT_NE(msg.find("unexpected '1.running_mean'"), std::string::npos) << msg;
    EXPECT_NE(msg.find("missing '2.weight'"), std::string::npos) << msg;
    // Non-strict: loads what matches, reports the rest.
    std::vector<std::string> skipped = load_model_state(path, other, false);
    EXPECT_FALSE(skipped.empty());
    EXPECT_EQ(other.state_dict()[0].tensor.to_vector<float>(), a->state_dict()[0].tensor.to_vector<float>());
    // Optimizer state that does not fit the optimizer.
    ParamStore s(*a);
    Adam adam(s, 0.01);
    save_checkpoint(path, *a, &adam, TrainState{});
    auto b = small_model(4, 6);
    ParamStore sb(*b);
    SGD sgd(sb, 0.1, 0.9);
    msg = error_of([&] { load_checkpoint(path, *b, &sgd); });
    EXPECT_NE(msg.find("optimizer_state does not match"), std::string::npos) << msg;
    EXPECT_NE(msg.find("momentum_buffer/0.weight"), std::string::npos) << msg;
}
