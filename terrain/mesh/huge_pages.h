// Transparent huge pages for the process's heap. A progressive mesh, its quadrics and its error
// fields are arrays of tens of MB read in no particular order, allocated fresh by every run; with
// 4 KB pages a QEM run on the bunny takes about 4,400 page faults, and on this project's VMs a
// fault costs several microseconds (docs/benchmarks.md: QEM 1.35 x faster, tile builds 1.2-1.3 x).
// glibc serves its heap from huge pages when the tunable glibc.malloc.hugetlb=1 is set, and it
// reads its tunables only when a process starts.
#pragma once

namespace terrain {

// Call early in main(), before any large allocation. When GLIBC_TUNABLES does not mention
// glibc.malloc.hugetlb, adds glibc.malloc.hugetlb=1 to it and executes this same program again
// with the same arguments (same process id); the second start sees it and returns. A setting of the caller's (for
// example glibc.malloc.hugetlb=0, to turn it off) is left alone, and when the re-execution fails
// the program goes on as it is.
void use_huge_pages(char** argv);

}  // namespace terrain
