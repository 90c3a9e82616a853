// Candidate views and the synced global augmentation (views.h).
#include "detectors/lsf/views.h"

#include <set>

#include "lib/core/check.h"

namespace lsf::det {

namespace {

constexpr const char* kCandidateForm = "a beam count in [1, 256] with an optional '^' (e.g. '64', '32', '16^')";

bool try_parse(const std::string& name, CandidateDensity* c) {
    c->name = name;
    std::string digits = name;
    c->halve = !digits.empty() && digits.back() == '^';
    if (c->halve) digits.pop_back();
    bool ok = !digits.empty() && digits.size() <= 3 && digits[0] != '0';
    for (char ch : digits) ok = ok && ch >= '0' && ch <= '9';
    if (!ok) return false;
    c->beams = std::stoi(digits);
    return c->beams <= 256;
}

}  // namespace

CandidateDensity parse_candidate(const std::string& name) {
    CandidateDensity c;
    LSF_CHECK(try_parse(name, &c), "LSF candidate '%s': expected %s", name.c_str(), kCandidateForm);
    return c;
}

std::vector<CandidateDensity> parse_candidates(const std::vector<std::string>& names) {
    LSF_CHECK(!names.empty(), "LSF candidates: the list is empty (e.g. ['64', '32', '16^'])");
    std::vector<CandidateDensity> out(names.size());
    std::set<std::string> seen;
    for (size_t i = 0; i < names.size(); ++i) {
        LSF_CHECK(try_parse(names[i], &out[i]), "LSF candidates entry %zu, '%s': expected %s", i, names[i].c_str(),
                  kCandidateForm);
        LSF_CHECK(seen.insert(names[i]).second, "LSF candidates entry %zu: '%s' appears twice", i, names[i].c_str());
    }
    return out;
}

std::vector<PointCloud> make_candidate_views(const PointCloud& pc, const beams::BeamLabels& labels,
                                             const std::vector<CandidateDensity>& candidates) {
    std::vector<PointCloud> views;
    views.reserve(candidates.size());
    for (const CandidateDensity& c : candidates) {
        LSF_CHECK(c.beams >= 1 && labels.beams >= c.beams && labels.beams % c.beams == 0,
                  "LSF candidate '%s': the frame has %d beams (%s labels), not a multiple of %d", c.name.c_str(),
                  labels.beams, beams::beam_method_name(labels.method), c.beams);
        views.push_back(beams::downsample_beams(pc, labels, labels.beams / c.beams, c.halve ? 2 : 1));
    }
    return views;
}

augment::GlobalParams augment_views_synced(const augment::GlobalAugConfig& cfg, Rng& rng, augment::AugFrame* teacher,
                                           std::vector<augment::AugFrame>* candidates) {
    const augment::GlobalParams p = augment::draw_global(cfg, rng);
    augment::apply_global(p, teacher);
    for (augment::AugFrame& f : *candidates) augment::apply_global(p, &f);
    return p;
}

}  // namespace lsf::det
