// terrain-lod: one binary, one subcommand per pipeline step plus `serve`.
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include "service/args.h"
#include "service/commands/commands.h"
#include "terrain/mesh/huge_pages.h"

using terrain::cli::Command;

static void print_overview() {
    std::printf("terrain-lod: terrain simplification with collapse trees, quantized-mesh tiles, bbox refinement\n\n"
                "usage: terrain-lod <command> [options]   (terrain-lod <command> --help for details)\n\ncommands:\n");
    for (const Command& c : terrain::cli::commands()) std::printf("  %-12s %s\n", c.name, c.summary);
}

int main(int argc, char** argv) {
    if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") {
        print_overview();
        return argc < 2 ? 2 : 0;
    }
    const std::string name = argv[1];
    for (const Command& c : terrain::cli::commands()) {
        if (name != c.name) continue;
        std::vector<std::string> args(argv + 2, argv + argc);
        for (const std::string& a : args)
            if (a == "--help" || a == "-h") {
                std::printf("%s\n", c.usage);
                return 0;
            }
        if (c.large_heap) terrain::use_huge_pages(argv);
        try {
            return c.run(args);
        } catch (const terrain::cli::UsageError& e) {
            std::fprintf(stderr, "terrain-lod %s: %s\n\n%s\n", c.name, e.what(), c.usage);
            return 2;
        } catch (const std::exception& e) {
            std::fprintf(stderr, "terrain-lod %s: error: %s\n", c.name, e.what());
            return 1;
        }
    }
    std::fprintf(stderr, "terrain-lod: unknown command '%s'\n\n", name.c_str());
    print_overview();
    return 2;
}
