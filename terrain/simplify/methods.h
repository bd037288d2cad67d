// The simplification methods by name, for the CLI and the service: a new method is one row in
// methods.cpp (its function takes the progressive mesh and the target face count).
#pragma once

#include <string>
#include <vector>

#include "terrain/simplify/greedy.h"

namespace terrain {

struct SimplifyMethod {
    const char* name;
    const char* summary;
    SimplifyResult (*run)(ProgressiveMesh& pm, size_t target_faces);
};

const std::vector<SimplifyMethod>& simplify_methods();
// nullptr when no method has that name.
const SimplifyMethod* find_simplify_method(const std::string& name);
// "qem|shortest|..." for usage texts.
std::string simplify_method_names();

}  // namespace terrain
