// state_mismatches / join_problems (see state_dict.h).
#include "nn/state_dict.h"

#include <map>
#include <set>

namespace lsf::nn {

std::vector<std::string> state_mismatches(const std::vector<NamedTensor>& given,
                                          const std::vector<NamedTensor>& expected, const std::string& owner) {
    std::map<std::string, const Tensor*> by_name;
    for (const NamedTensor& t : given) by_name[t.name] = &t.tensor;
    std::vector<std::string> problems;
    std::set<std::string> seen;
    for (const NamedTensor& e : expected) {
        seen.insert(e.name);
        auto it = by_name.find(e.name);
        if (it == by_name.end())
            problems.push_back("missing '" + e.name + "'");
        else if (it->second->shape() != e.tensor.shape() || it->second->dtype() != e.tensor.dtype())
            problems.push_back("'" + e.name + "' is " + it->second->str() + " in the file, " + e.tensor.str() +
                               " in the " + owner);
    }
    for (const NamedTensor& t : given)
        if (!seen.count(t.name)) problems.push_back("unexpected '" + t.name + "'");
    return problems;
}

std::string join_problems(const std::vector<std::string>& p) {
    std::string msg;
    for (size_t i = 0; i < p.size() && i < 8; ++i) msg += (i ? "; " : "") + p[i];
    if (p.size() > 8) msg += strprintf("; ... (%zu problems in all)", p.size());
    return msg;
}

}  // namespace lsf::nn
