// The terrain-lod subcommands. Each lives in service/commands/<name>.cpp, parses its own options
// with Args, prints its result as JSON on stdout, and returns the process exit code
// (0 done, 1 the input could not be processed, 2 a wrong command line).
#pragma once

#include <string>
#include <vector>

namespace terrain::cli {

struct Command {
    const char* name;
    const char* summary;
    const char* usage;  // full --help text
    int (*run)(const std::vector<std::string>& args);
};

// All subcommands, in the order `terrain-lod --help` lists them.
const std::vector<Command>& commands();

}  // namespace terrain::cli
