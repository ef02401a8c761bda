// Learner benchmarks, on the real fdp_learner training loop (learner::run_training: batch
// sampling from an HDF5 dataset, forward, backward, AdamW, EMA):
//   - training steps/s of the shipped DP (K = 1, width 330) and FDP K = 4 (width 128) configs
//     at batch 64 and 256, FDP against DP in the same run (median over windows of steps);
//   - the same for the shipped image configs (fdp_k4_image, dp_image: 64x64 frames), against
//     the low-dim FDP K=4 at batch 64 in the same run, with the image run's peak memory;
//   - peak resident memory of the learner, and its drift over a long run with validation and
//     periodic checkpoints (resident size after warm-up against the end).
#include <torch/torch.h>
#include <unistd.h>
#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>

#include "common/process_info.h"
#include "common/runtime_env.h"
#include "common/stats.h"
#include "learner/train_job.h"
#include "policy/policy.h"
#include "sim_worker/collect.h"
#include "sim_worker/suite.h"

namespace {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using namespace fdp;

struct Rate {
  double steps_per_s = 0;
  int64_t parameters = 0;
};

// Steps/s of `config` at `batch`: median over windows of `window` steps after `warmup` steps.
Rate training_rate(const std::vector<std::string>& data, const std::string& config, int64_t batch,
                   int64_t warmup, int64_t windows, int64_t window, const fs::path& dir) {
  learner::TrainOptions o;
  o.data = data;
  o.config = config;
  o.batch = batch;
  o.out = (dir / "rate.pb").string();
  o.steps = warmup + windows * window;
  o.val_every = o.steps + 1;  // no validation, one checkpoint at the end
  o.checkpoint_every = o.steps + 1;
  std::vector<double> rates;
  Clock::time_point t0;
  Rate r;
  o.after_step = [&](policy::Policy& p, int64_t done) {
    if (done == warmup) {
      t0 = Clock::now();
      r.parameters = p.parameter_report().total;
    } else if (done > warmup && (done - warmup) % window == 0) {
      const auto now = Clock::now();
      rates.push_back(window / std::chrono::duration<double>(now - t0).count());
      t0 = now;
    }
  };
  fs::remove(o.out);
  learner::run_training(o);
  r.steps_per_s = stats::median(rates);
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"learner benchmarks: training steps/s (DP vs FDP K=4), memory drift"};
  int64_t windows = 5, window = 40, drift_steps = 3000;
  app.add_option("--windows", windows, "timed windows per configuration");
  app.add_option("--window", window, "steps per timed window");
  app.add_option("--drift-steps", drift_steps, "steps of the long run (memory drift)");
  CLI11_PARSE(app, argc, argv);
  runtime::prepare_process(argv, {1});
  torch::set_num_threads(runtime::thread_count());

  const fs::path dir =
      fs::temp_directory_path() / ("fdp_bench_learner_" + std::to_string(getpid()));
  fs::create_directories(dir);
  std::vector<std::string> data;
  for (const char* task : {"reach", "push", "door-open"}) {
    sim::CollectOptions co;
    co.episodes = 10;
    co.threads = 1;
    data.push_back((dir / (std::string(task) + ".hdf5")).string());
    sim::collect(sim::load_task(task), data.back(), co);
  }
  const std::string configs = FDP_SOURCE_DIR "/learner/configs/";
  std::printf("fdp_learner training loop on 3 tasks x 10 demonstrations, %d LibTorch thread(s)\n",
              torch::get_num_threads());
  std::printf("steps/s: median of %ld windows of %ld steps after %ld warm-up steps\n\n",
              long(windows), long(window), long(window));
  std::printf("%-30s %12s %12s %12s\n", "config", "parameters", "batch 64", "batch 256");
  double ratio[2] = {0, 0};
  double dp[2] = {0, 0};
  for (const auto& [name, file] : {std::pair{"DP (K=1, width 330)", "dp.pbtxt"},
                                   std::pair{"FDP K=4 (width 128)", "fdp_k4.pbtxt"}}) {
    Rate r64 = training_rate(data, configs + file, 64, window, windows, window, dir);
    Rate r256 = training_rate(data, configs + file, 256, window, windows, window, dir);
    std::printf("%-30s %12ld %12.1f %12.1f\n", name, long(r64.parameters), r64.steps_per_s,
                r256.steps_per_s);
    if (dp[0] == 0) {
      dp[0] = r64.steps_per_s;
      dp[1] = r256.steps_per_s;
    } else {
      ratio[0] = r64.steps_per_s / dp[0];
      ratio[1] = r256.steps_per_s / dp[1];
    }
  }
  std::printf("%-30s %12s %11.2fx %11.2fx\n\n", "FDP K=4 / DP (speed)", "", ratio[0], ratio[1]);

  // Image policies: the same tasks with 64x64 agent-view frames (the shipped configs' size).
  std::vector<std::string> image_data;
  for (const char* task : {"reach", "push", "door-open"}) {
    sim::CollectOptions co;
    co.episodes = 10;
    co.threads = 1;
    co.width = co.height = 64;
    image_data.push_back((dir / (std::string(task) + "_images.hdf5")).string());
    sim::collect(sim::load_task(task), image_data.back(), co);
  }
  std::printf("image policies (64x64 frames, crop 58x58), batch 64, against low-dim FDP K=4:\n");
  std::printf("%-30s %12s %12s %12s %12s\n", "config", "parameters", "batch 64", "vs low-dim",
              "process peak MB");
  const double low_dim = dp[0] > 0 ? dp[0] * ratio[0] : 0;  // FDP K=4 at batch 64
  for (const auto& [name, file] : {std::pair{"DP images (K=1)", "dp_image.pbtxt"},
                                   std::pair{"FDP K=4 images", "fdp_k4_image.pbtxt"}}) {
    Rate r = training_rate(image_data, configs + file, 64, window, windows, window, dir);
    std::printf("%-30s %12ld %12.1f %11.3fx %12.0f\n", name, long(r.parameters), r.steps_per_s,
                low_dim > 0 ? r.steps_per_s / low_dim : 0.0, process::peak_rss_bytes() / 1048576.0);
  }
  std::printf("\n");

  // Memory over a long run: FDP K=4, batch 64, validation every 250 and a checkpoint every 500
  // steps, as `fdp_learner train` runs it.
  learner::TrainOptions o;
  o.data = data;
  o.config = configs + "fdp_k4.pbtxt";
  o.batch = 64;
  o.out = (dir / "drift.pb").string();
  o.steps = drift_steps;
  o.val_every = 250;
  o.checkpoint_every = 500;
  const int64_t warm = std::min<int64_t>(500, drift_steps / 4);
  std::vector<std::pair<int64_t, double>> rss;  // (step, MB)
  o.after_step = [&](policy::Policy&, int64_t done) {
    if (done % 250 == 0) rss.emplace_back(done, process::current_rss_bytes() / 1048576.0);
  };
  const auto t0 = Clock::now();
  learner::run_training(o);
  const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  double at_warm = 0, last = rss.empty() ? 0 : rss.back().second, high = 0;
  for (const auto& [step, mb] : rss) {
    if (step <= warm) at_warm = mb;
    if (step >= warm) high = std::max(high, mb);
  }
  std::printf(
      "long run: FDP K=4, batch 64, %ld steps in %.0f s (validation every 250, checkpoint "
      "every 500)\n",
      long(drift_steps), seconds);
  std::printf("  resident MB by step:");
  for (const auto& [step, mb] : rss) std::printf(" %ld:%.0f", long(step), mb);
  std::printf(
      "\n  after warm-up (step %ld) %.1f MB, highest after it %.1f MB, at the end %.1f MB: "
      "drift %+.1f MB (%+.2f MB per 1000 steps)\n",
      long(warm), at_warm, high, last, last - at_warm,
      (last - at_warm) * 1000.0 / std::max<int64_t>(1, drift_steps - warm));
  std::printf("  peak resident memory of the process %.1f MB\n",
              process::peak_rss_bytes() / 1048576.0);
  fs::remove_all(dir);
  return 0;
}
