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
    // Runs with huge pages (terrain/mesh/huge_pages.h: a re-execution, about as long as a start of
    // the binary): false for a command whose heap stays small, where that would double its time.
    bool large_heap = true;
};

// All subcommands, in the order `terrain-lod --help` lists them.
const std::vector<Command>& commands();

}  // namespace terrain::cli
