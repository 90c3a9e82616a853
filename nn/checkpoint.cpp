// save_checkpoint / load_checkpoint / load_model_state: the model, optimizer and training state
// mapped onto checkpoint entries (see checkpoint.h), with strict name/shape matching.
#include "nn/checkpoint.h"

#include <cmath>
#include <cstring>
#include <map>

#include "nn/state_dict.h"

namespace lsf::nn {
namespace {
const char* kModel = "model_state/";
const char* kOptim = "optimizer_state/";
const char* kRng = "rng/";
const char* kExtra = "extra/";

bool starts_with(const std::string& s, const char* p) { return s.rfind(p, 0) == 0; }

// The entries of `data` under `prefix`, prefix stripped.
std::vector<NamedTensor> section(const CheckpointData& data, const char* prefix) {
    std::vector<NamedTensor> out;
    for (const NamedTensor& t : data.tensors)
        if (starts_with(t.name, prefix)) out.push_back({t.name.substr(std::strlen(prefix)), t.tensor});
    return out;
}

int64_t scalar_i64(const CheckpointData& d, const std::string& name, const std::string& path) {
    const Tensor* t = d.find_tensor(name);
    LSF_CHECK(t, "checkpoint '%s': no '%s' entry", path.c_str(), name.c_str());
    LSF_CHECK(t->dtype() == DType::i64 && t->numel() == 1, "checkpoint '%s': '%s' is %s, expected an i64 scalar",
              path.c_str(), name.c_str(), t->str().c_str());
    return t->data<int64_t>()[0];
}

void copy_matching(Module& model, const std::vector<NamedTensor>& file) {
    std::map<std::string, const Tensor*> by_name;
    for (const NamedTensor& t : file) by_name[t.name] = &t.tensor;
    for (NamedTensor& m : model.state_dict()) {
        auto it = by_name.find(m.name);
        if (it != by_name.end() && it->second->shape() == m.tensor.shape() && it->second->dtype() == m.tensor.dtype())
            m.tensor.copy_from(*it->second);  // in place: ParamStore views stay valid
    }
}
// Refuses a state with NaN / Inf values (`what` says where it comes from or goes to).
void check_finite(const std::vector<NamedTensor>& state, const std::string& what) {
    const NonFiniteReport r = find_non_finite(state);
    LSF_CHECK(!r.any(), "%s: %s", what.c_str(), r.str().c_str());
}
}  // namespace

NonFiniteReport find_non_finite(const std::vector<NamedTensor>& tensors) {
    NonFiniteReport r;
    for (const NamedTensor& t : tensors) {
        int64_t bad = 0;
        const int64_t n = t.tensor.numel();
        if (t.tensor.dtype() == DType::f32) {
            const float* p = t.tensor.data<float>();
            for (int64_t i = 0; i < n; ++i) bad += !std::isfinite(p[i]);
        } else if (t.tensor.dtype() == DType::f64) {
            const double* p = t.tensor.data<double>();
            for (int64_t i = 0; i < n; ++i) bad += !std::isfinite(p[i]);
        }
        if (bad == 0) continue;
        if (r.tensors++ == 0) {
            r.name = t.name;
            r.count = bad;
        }
    }
    return r;
}

std::string NonFiniteReport::str() const {
    if (!any()) return "all values finite";
    std::string s = strprintf("'%s' holds %lld non-finite value%s (NaN/Inf)", name.c_str(), (long long)count,
                              count == 1 ? "" : "s");
    if (tensors > 1) s += strprintf(" (+%lld more tensor%s)", (long long)(tensors - 1), tensors == 2 ? "" : "s");
    return s;
}

const RngState* TrainState::find_rng(const std::string& name) const {
    for (const auto& r : rngs)
        if (r.first == name) return &r.second;
    return nullptr;
}

void save_checkpoint(const std::string& path, const Module& model, const Optimizer* opt, const TrainState& st) {
    CheckpointData d;
    for (const NamedTensor& t : model.state_dict()) d.tensors.push_back({kModel + t.name, t.tensor});
    if (opt)
        for (const NamedTensor& t : opt->state()) d.tensors.push_back({kOptim + t.name, t.tensor});
    d.tensors.push_back({"epoch", Tensor::scalar<int64_t>(st.epoch)});
    d.tensors.push_back({"it", Tensor::scalar<int64_t>(st.it)});
    for (const auto& [name, s] : st.rngs) {
        std::vector<int64_t> words(4);
        std::memcpy(words.data(), s.data(), sizeof(RngState));
        d.tensors.push_back({kRng + name, Tensor::from_vector<int64_t>(words, {4})});
    }
    for (const NamedTensor& t : st.extra) d.tensors.push_back({kExtra + t.name, t.tensor});
    d.texts.push_back({"config", st.config});
    check_finite(d.tensors, "checkpoint '" + path + "' not written");
    checkpoint_write(path, d);
}

TrainState load_checkpoint(const std::string& path, Module& model, Optimizer* opt) {
    CheckpointData d = checkpoint_read(path);
    std::vector<NamedTensor> ms = section(d, kModel), os = section(d, kOptim);
    std::vector<std::string> problems = state_mismatches(ms, model.state_dict(), "model");
    LSF_CHECK(problems.empty(), "checkpoint '%s': model_state does not match the model: %s", path.c_str(),
              join_problems(problems).c_str());
    check_finite(ms, "checkpoint '" + path + "': model_state");
    if (opt) {
        LSF_CHECK(!os.empty(), "checkpoint '%s' has no optimizer_state (saved without an optimizer)", path.c_str());
        std::vector<std::string> op = state_mismatches(os, opt->state(), "optimizer");
        LSF_CHECK(op.empty(), "checkpoint '%s': optimizer_state does not match the optimizer: %s", path.c_str(),
                  join_problems(op).c_str());
        check_finite(os, "checkpoint '" + path + "': optimizer_state");
    }
    TrainState st;
    st.epoch = scalar_i64(d, "epoch", path);
    st.it = scalar_i64(d, "it", path);
    for (const NamedTensor& t : d.tensors) {
        if (!starts_with(t.name, kRng)) continue;
        LSF_CHECK(t.tensor.dtype() == DType::i64 && t.tensor.numel() == 4,
                  "checkpoint '%s': '%s' is %s, expected i64 (4)", path.c_str(), t.name.c_str(),
                  t.tensor.str().c_str());
        RngState s;
        std::memcpy(s.data(), t.tensor.raw(), sizeof(RngState));
        LSF_CHECK(s[0] | s[1] | s[2] | s[3], "checkpoint '%s': '%s' is the invalid all-zero RNG state", path.c_str(),
                  t.name.c_str());
        st.rngs.push_back({t.name.substr(std::strlen(kRng)), s});
    }
    for (const NamedTensor& t : d.tensors)
        if (starts_with(t.name, kExtra)) st.extra.push_back({t.name.substr(std::strlen(kExtra)), t.tensor});
    if (const std::string* c = d.find_text("config")) st.config = *c;
    // Everything checked: now modify.
    copy_matching(model, ms);
    if (opt) opt->load_state(os, "checkpoint '" + path + "'");
    return st;
}

std::vector<std::string> load_state_dict(Module& model, const std::vector<NamedTensor>& state, bool strict,
                                         const std::string& what) {
    std::vector<std::string> problems = state_mismatches(state, model.state_dict(), "model");
    LSF_CHECK(!strict || problems.empty(), "%s: model_state does not match the model: %s", what.c_str(),
              join_problems(problems).c_str());
    check_finite(state, what + ": model_state");
    copy_matching(model, state);
    return problems;
}

std::vector<std::string> load_model_state(const std::string& path, Module& model, bool strict) {
    return load_model_state(checkpoint_read(path), path, model, strict);
}

std::vector<std::string> load_model_state(const CheckpointData& d, const std::string& path, Module& model,
                                          bool strict) {
    std::vector<NamedTensor> ms = section(d, kModel);
    LSF_CHECK(!ms.empty(), "checkpoint '%s' has no model_state entries", path.c_str());
    return load_state_dict(model, ms, strict, "checkpoint '" + path + "'");
}

}  // namespace lsf::nn
