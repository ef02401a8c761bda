// Simulation benchmarks. Every figure is the median of repeated runs and is printed against a
// baseline measured in the same run:
//   - raw mj_step/s of the bare scene (hand only), the floor every task builds on;
//   - env steps/s per task on one thread (1 env step = 5 mj_steps + observation);
//   - all environments of one process (OpenMP, one mjData each) vs one thread;
//   - render ms/frame at 64x64 (the image configs), 84x84 and 128x128 vs one env step;
//   - collection episodes/s (low-dim; with 84x84 images; 1 vs all threads).
#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>
#include <vector>

#include "common/runtime_env.h"
#include "common/stats.h"
#include "sim_worker/collect.h"
#include "sim_worker/env.h"
#include "sim_worker/omp_env.h"
#include "sim_worker/renderer.h"
#include "sim_worker/scripted.h"
#include "sim_worker/suite.h"
#include "sim_worker/vec_env.h"

using namespace fdp::sim;
using Clock = std::chrono::steady_clock;

namespace {

constexpr int kReps = 5;

double seconds(const std::function<void()>& f) {
  const auto t0 = Clock::now();
  f();
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Median over kReps of `per_run(rep)` (a rate or a time).
double med(const std::function<double(int)>& per_run) {
  std::vector<double> v;
  for (int r = 0; r < kReps; ++r) v.push_back(per_run(r));
  return fdp::stats::median(v);
}

// Env steps/s of `task` driven by its scripted demonstrator (episodes restarted as needed).
double env_steps_per_second(const std::shared_ptr<const Task>& task, int steps, uint64_t seed) {
  Env env(task);
  ScriptedPolicy p("mixed");
  Observation o = env.reset(seed);
  p.reset(*task, seed);
  const double s = seconds([&] {
    for (int i = 0; i < steps; ++i) {
      if (env.done()) {
        o = env.reset(++seed);
        p.reset(*task, seed);
      }
      o = env.step(p.act({&o})[0]).obs;
    }
  });
  return steps / s;
}

}  // namespace

int main(int argc, char** argv) {
  fdp::runtime::prepare_process(argv, {});
  fdp::sim::prefer_passive_openmp_wait(argv);
  // Optional section filter: physics | vec | render | collect (default: all).
  const std::string only = argc > 1 ? argv[1] : "";
  const auto want = [&](const char* s) { return only.empty() || only == s; };
  const int threads = std::max(1, omp_get_num_procs());
  auto suite = load_suite();
  std::printf("# fdp sim benchmarks (median of %d runs; %d hardware threads)\n\n", kReps, threads);

  // Baseline: raw mj_step of the bare scene.
  auto reach = load_task("reach");
  const double raw = med([&](int) {
    mjData* d = mj_makeData(reach->model());
    const int n = 50000;
    const double s = seconds([&] {
      for (int i = 0; i < n; ++i) mj_step(reach->model(), d);
    });
    mj_deleteData(d);
    return n / s;
  });
  std::printf(
      "## Physics, one thread\n\nbaseline: raw mj_step of the bare scene (hand + goal): "
      "%.0f mj_step/s (= %.0f env-step equivalents/s at frame skip %d)\n\n",
      raw, raw / kFrameSkip, kFrameSkip);
  if (want("physics"))
    std::printf("| task | env steps/s | mj_step/s | vs bare scene |\n|---|---:|---:|---:|\n");
  std::vector<double> per_task;
  for (const auto& t : suite) {
    if (!want("physics") && t->name() != "pick-place") {
      per_task.push_back(0);
      continue;
    }
    const double r = med([&](int rep) { return env_steps_per_second(t, 3000, 100 * rep); });
    per_task.push_back(r);
    if (want("physics"))
      std::printf("| %s | %.0f | %.0f | %.2fx |\n", t->name().c_str(), r, r * kFrameSkip,
                  r * kFrameSkip / raw);
  }
  std::printf("\n");

  // All environments of one process.
  auto push = load_task("push");
  auto pick = load_task("pick-place");
  if (want("vec")) {
    std::printf(
        "## All environments of one process (VecEnv: lockstep, OpenMP, one mjData each)\n\n");
    std::printf(
        "| task | threads | envs | total env steps/s | per env | vs 1 thread 1 env |\n"
        "|---|---:|---:|---:|---:|---:|\n");
    for (const auto& t : {push, pick}) {
      double base = 0;
      for (auto cfg : {std::pair{1, 1}, std::pair{1, 4}, std::pair{threads, threads},
                       std::pair{threads, 4 * threads}}) {
        const int th = cfg.first, envs = cfg.second;
        const double total = med([&](int rep) {
          VecEnv venv(t, envs, th);
          std::vector<ScriptedPolicy> pol(envs, ScriptedPolicy("mixed"));
          auto obs = venv.reset(1000 * rep);
          for (int i = 0; i < envs; ++i) pol[i].reset(*t, 1000 * rep + i);
          const int steps = 1500 / envs + 100;
          std::vector<Action> acts(envs);
          const double s = seconds([&] {
            for (int k = 0; k < steps; ++k) {
              for (int i = 0; i < envs; ++i) acts[i] = pol[i].act({&obs[i]})[0];
              auto res = venv.step(acts);
              for (int i = 0; i < envs; ++i) {
                obs[i] = std::move(res[i].obs);
                if (res[i].done) {  // restart finished episodes (serially: rare)
                  const uint64_t seed = 1000 * rep + envs * (k + 1) + i;
                  obs[i] = venv.env(i).reset(seed);
                  pol[i].reset(*t, seed);
                }
              }
            }
          });
          return envs * steps / s;
        });
        if (th == 1 && envs == 1) base = total;
        std::printf("| %s | %d | %d | %.0f | %.0f | %.2fx |\n", t->name().c_str(), th, envs, total,
                    total / envs, total / base);
      }
    }
    std::printf("\n");
  }

  // Rendering.
  if (want("render")) {
    std::printf("## Offscreen rendering (OSMesa, camera \"front\", pick-place scene)\n\n");
    const double step_ms = 1000.0 / per_task[2];
    std::printf("baseline: one env step of pick-place = %.3f ms\n\n", step_ms);
    std::printf("| size | shadows | ms/frame | vs one env step |\n|---|---|---:|---:|\n");
    {
      Env env(pick);
      env.reset(0);
      for (auto size :
           {std::pair{64, 64}, std::pair{84, 84}, std::pair{128, 128}, std::pair{256, 192}}) {
        for (bool shadows : {true, false}) {
          const int w = size.first, h = size.second;
          RenderOptions ro;
          ro.shadows = shadows;
          Renderer r(pick->model(), w, h, ro);
          std::vector<uint8_t> img;
          r.render(env.data(), pick->camera_id, img);  // warm-up
          const double ms = med([&](int) {
            const int n = 40;
            return 1000.0 * seconds([&] {
                     for (int i = 0; i < n; ++i) r.render(env.data(), pick->camera_id, img);
                   }) /
                   n;
          });
          std::printf("| %dx%d | %s | %.2f | %.1fx |\n", w, h, shadows ? "on (default)" : "off", ms,
                      ms / step_ms);
        }
      }
    }
    std::printf("\n");
  }

  // Collection.
  if (!want("collect")) return 0;
  std::printf("## Collection (scripted, mixed strategies, push, 16 demos per run)\n\n");
  std::printf("| images | threads | episodes/s | vs low-dim 1 thread |\n|---|---:|---:|---:|\n");
  double base = 0;
  const auto out = std::string("/tmp/fdp_bench_collect_") + std::to_string(::getpid()) + ".hdf5";
  for (auto cfg :
       {std::pair{0, 1}, std::pair{0, threads}, std::pair{84, 1}, std::pair{84, threads}}) {
    const int img = cfg.first, th = cfg.second;
    const double eps = med([&](int rep) {
      CollectOptions o;
      o.episodes = 16;
      o.seed = 500 * rep;
      o.threads = th;
      o.width = o.height = img;
      auto s = collect(push, out, o);
      return s.demos / s.seconds;
    });
    if (img == 0 && th == 1) base = eps;
    std::printf("| %s | %d | %.2f | %.2fx |\n", img ? "84x84" : "none", th, eps, eps / base);
  }
  std::remove(out.c_str());
  return 0;
}
