#include "terrain/simplify/methods.h"

#include "terrain/simplify/anneal.h"
#include "terrain/simplify/qem.h"

namespace terrain {

static SimplifyResult run_qem(ProgressiveMesh& pm, size_t target) { return simplify_qem(pm, target); }
// QEM start, then annealing with the default options (the CLI exposes the rest).
static SimplifyResult run_sa(ProgressiveMesh& pm, size_t target) {
    SimplifyResult r = simplify_qem(pm, target);
    anneal(pm);
    return r;
}

const std::vector<SimplifyMethod>& simplify_methods() {
    static const std::vector<SimplifyMethod> all = {
        {"qem", "greedy quadric error metric, endpoint placement (Garland-Heckbert)", run_qem},
        {"shortest", "greedy shortest edge first", simplify_shortest_edge},
        {"sa", "simulated annealing over collapse trees from a greedy start (paper section IV)", run_sa},
    };
    return all;
}

const SimplifyMethod* find_simplify_method(const std::string& name) {
    for (const SimplifyMethod& m : simplify_methods())
        if (name == m.name) return &m;
    return nullptr;
}

std::string simplify_method_names() {
    std::string s;
    for (const SimplifyMethod& m : simplify_methods()) {
        if (!s.empty()) s += '|';
        s += m.name;
    }
    return s;
}

}  // namespace terrain
