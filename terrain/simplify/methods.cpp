#include "terrain/simplify/methods.h"

#include "terrain/simplify/qem.h"

namespace terrain {

static SimplifyResult run_qem(ProgressiveMesh& pm, size_t target) { return simplify_qem(pm, target); }

const std::vector<SimplifyMethod>& simplify_methods() {
    static const std::vector<SimplifyMethod> all = {
        {"qem", "greedy quadric error metric, endpoint placement (Garland-Heckbert)", run_qem},
        {"shortest", "greedy shortest edge first", simplify_shortest_edge},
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
