#include "common/runtime_env.h"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "common/error.h"
#include "common/log.h"

namespace fdp::runtime {
namespace {

constexpr const char* kForcedMarker = "FDP_FORCED_OPENBLAS_CORETYPE";
constexpr const char* kNoForce = "FDP_NO_FORCE_OPENBLAS_CORETYPE";
int g_threads = 1;

bool cpu_has(const std::string& flag) {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("flags", 0) != 0) continue;
    return line.find(" " + flag + " ") != std::string::npos ||
           line.find(" " + flag, line.size() - flag.size() - 1) != std::string::npos;
  }
  return false;
}

// The Fortran BLAS symbol that LibTorch's Linear/ConvTranspose calls end in.
extern "C" void sgemm_(const char* ta, const char* tb, const int* m, const int* n, const int* k,
                       const float* alpha, const float* a, const int* lda, const float* b,
                       const int* ldb, const float* beta, float* c, const int* ldc);

// One GEMM through the loaded BLAS against a plain double-precision loop.
bool blas_gemm_matches_reference() {
  const int m = 67, n = 45, k = 129;  // odd sizes exercise the kernels' edge paths
  std::vector<float> a(m * k), b(k * n), c(m * n, 0.f);
  uint32_t state = 12345;
  auto next = [&state] {
    state = state * 1664525u + 1013904223u;
    return static_cast<float>(state >> 8) / static_cast<float>(1u << 24) - 0.5f;
  };
  for (auto& x : a) x = next();
  for (auto& x : b) x = next();
  const float one = 1.f, zero = 0.f;
  sgemm_("N", "N", &m, &n, &k, &one, a.data(), &m, b.data(), &k, &zero, c.data(), &m);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < m; ++i) {
      double ref = 0;
      for (int p = 0; p < k; ++p) ref += double(a[i + p * m]) * double(b[p + j * k]);
      if (std::abs(ref - c[i + j * m]) > 1e-4 * (1.0 + std::abs(ref))) return false;
    }
  }
  return true;
}

[[noreturn]] void reexec(char** argv) {
  // Exec the resolved path, not /proc/self/exe itself: the latter would rename the process
  // "exe" in ps, top and pkill.
  char path[4096];
  const ssize_t n = readlink("/proc/self/exe", path, sizeof(path) - 1);
  if (n > 0) {
    path[n] = '\0';
    execv(path, argv);
  }
  execv("/proc/self/exe", argv);
  fail("re-exec of {} failed: {}", argv[0], std::strerror(errno));
}

}  // namespace

bool set_blas_environment() {
  bool changed = false;
  if (!std::getenv("OPENBLAS_NUM_THREADS")) {
    setenv("OPENBLAS_NUM_THREADS", "1", 1);
    changed = true;
  }
  if (!std::getenv("OPENBLAS_CORETYPE") && !std::getenv(kNoForce) && cpu_has("avx512f")) {
    const char* core = cpu_has("avx512_bf16") ? "Cooperlake" : "SkylakeX";
    setenv("OPENBLAS_CORETYPE", core, 1);
    setenv(kForcedMarker, core, 1);
    changed = true;
  }
  return changed;
}

void prepare_process(char** argv, const StartupOptions& options) {
  const bool need_reexec = set_blas_environment();
  if (options.threads > 0) {
    setenv("OMP_NUM_THREADS", std::to_string(options.threads).c_str(), 1);
  } else if (!std::getenv("OMP_NUM_THREADS")) {
    setenv("OMP_NUM_THREADS", "1", 1);
  }
  g_threads = std::max(1, std::atoi(std::getenv("OMP_NUM_THREADS")));
  // A file-size limit (ulimit -f) then fails the write with EFBIG, which the writer reports
  // and recovers from, instead of killing the process mid-file.
  std::signal(SIGXFSZ, SIG_IGN);
  if (need_reexec) reexec(argv);
  if (core_type_forced_by_fdp() && !blas_gemm_matches_reference()) {
    reexec_without_forced_core_type(argv);
  }
}

int thread_count() { return g_threads; }

bool core_type_forced_by_fdp() {
  const char* forced = std::getenv(kForcedMarker);
  const char* core = std::getenv("OPENBLAS_CORETYPE");
  return forced && core && std::strcmp(forced, core) == 0;
}

void reexec_without_forced_core_type(char** argv) {
  log::get("runtime")->warn(
      "OpenBLAS core type {} failed the GEMM check; using OpenBLAS's own choice",
      std::getenv("OPENBLAS_CORETYPE"));
  unsetenv("OPENBLAS_CORETYPE");
  unsetenv(kForcedMarker);
  setenv(kNoForce, "1", 1);
  reexec(argv);
}

}  // namespace fdp::runtime
