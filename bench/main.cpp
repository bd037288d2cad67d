// main() of the Google Benchmark binaries: the heap the terrain-lod binary runs with
// (terrain/mesh/huge_pages.h), then the library's own flags and run.
#include <benchmark/benchmark.h>

#include "terrain/mesh/huge_pages.h"

int main(int argc, char** argv) {
    terrain::use_huge_pages(argv);
    benchmark::Initialize(&argc, argv);
    if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}
