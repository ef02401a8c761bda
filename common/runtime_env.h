#pragma once
// Process start-up shared by every fdp executable: thread counts and OpenBLAS tuning.
//
// OpenBLAS reads OPENBLAS_CORETYPE / OPENBLAS_NUM_THREADS when it is loaded, before main(), so a
// process that wants them changed sets them and re-executes itself once. A value the user
// already set is never overridden.
#include <string>

namespace fdp::runtime {

struct StartupOptions {
  int threads = 0;  // 0: OMP_NUM_THREADS if set, else 1 (never left implicit).
};

// Call first in main(). May re-exec the process (same argv) with OpenBLAS variables set:
// OPENBLAS_NUM_THREADS=1 (LibTorch's OpenMP pool owns the cores) and, on CPUs whose AVX-512
// OpenBLAS 0.3.21 does not recognise, OPENBLAS_CORETYPE=SkylakeX. Sets OMP_NUM_THREADS.
void prepare_process(char** argv, const StartupOptions& options);

// The OpenBLAS variables prepare_process would set, set in this process's environment without
// re-executing; true when any was missing. A supervisor (fdp_launch) calls it so the processes
// it starts find them set and need no re-exec (about 0.6 s of loading LibTorch twice each).
bool set_blas_environment();

// The thread count prepare_process settled on.
int thread_count();

// Whether this process forced the core type itself (and so must verify it numerically).
bool core_type_forced_by_fdp();

// Re-exec with the core type that fdp forced removed (after a failed numerical check).
[[noreturn]] void reexec_without_forced_core_type(char** argv);

}  // namespace fdp::runtime
