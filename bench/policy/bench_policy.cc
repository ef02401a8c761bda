// Policy benchmarks: act() latency (batch 1 and 8, K = 1 and 4, 10 DDIM steps, default
// low-dim component) with components evaluated as one stacked computation vs one after
// another; training-step time K = 1 vs K = 4 at batch 64 and 256. Medians of repeated runs.
#include <ATen/CPUGeneratorImpl.h>
#include <torch/torch.h>
#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <optional>

#include "common/runtime_env.h"
#include "common/stats.h"
#include "policy/config.h"
#include "policy/model.h"
#include "policy/nn/kernels.h"
#include "policy/policy.h"

using namespace fdp::policy;
using Clock = std::chrono::steady_clock;

namespace {

double median_ms(int reps, const std::function<void()>& f) {
  f();  // warm-up
  std::vector<double> t;
  for (int i = 0; i < reps; ++i) {
    auto s = Clock::now();
    f();
    t.push_back(std::chrono::duration<double, std::milli>(Clock::now() - s).count());
  }
  return fdp::stats::median(t);
}

// Median over `reps` samples of the mean time of `inner` calls, in microseconds.
double median_us(int reps, int inner, const std::function<void()>& f) {
  return 1000.0 / inner * median_ms(reps, [&] {
           for (int i = 0; i < inner; ++i) f();
         });
}

// The same measurement with the inference kernels on and off (the LibTorch baseline),
// interleaved so machine noise hits both alike; medians of three medians.
std::pair<double, double> kernels_vs_torch(int reps, const std::function<double()>& measure) {
  std::vector<double> on, off;
  for (int r = 0; r < 3; ++r) {
    nn::enable_kernels(true);
    on.push_back(measure());
    nn::enable_kernels(false);
    off.push_back(measure());
  }
  nn::enable_kernels(true);
  return {fdp::stats::median(on), fdp::stats::median(off)};
}

// The baseline: each component is its own network, evaluated one after another.
class LoopScore : public ScoreFunction {
 public:
  explicit LoopScore(PolicyModel& m) {
    for (int64_t i = 0; i < m.num_components(); ++i) {
      auto s = m.slot(i);
      singles_.push_back(m.groups()[s.group].stack->select({s.row}));
    }
  }
  // Same per-request and per-timestep caching as the stacked path, one component at a time.
  void prepare(const torch::Tensor& cond, const std::vector<int64_t>& components) override {
    caches_.clear();
    for (auto& s : singles_) caches_.push_back(s->prepare(cond));
  }
  torch::Tensor operator()(const torch::Tensor& x, int64_t timestep, const torch::Tensor& cond,
                           const std::vector<int64_t>& components) override {
    std::vector<torch::Tensor> out;
    for (auto c : components)
      out.push_back(singles_[c]->forward_prepared(x, timestep, cond, caches_[c].get())[0]);
    return torch::stack(out);
  }

 private:
  std::vector<std::shared_ptr<ComponentStack>> singles_;
  std::vector<std::unique_ptr<RequestCache>> caches_;
};

// act() with a given score function: encode, route once, sample.
torch::Tensor act_with(Policy& p, ScoreFunction& score, const Observation& obs, uint64_t seed,
                       int64_t top_k = 0) {
  torch::NoGradGuard ng;
  auto cond = p.encode(obs);
  auto plan = plan_components(p.route(cond), top_k, {}, true);
  SeededNoise noise({seed}, {obs.batch()});
  return sample(p.schedule(), SamplerKind::kDdim, 10, score, cond, plan, noise,
                p.config().horizon(), p.config().action_dim());
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"policy benchmarks"};
  int reps = 30, threads = 0, train_reps = 8;
  int64_t obs_dim = 39, action_dim = 4, width = 128, depth = 3;
  app.add_option("--reps", reps);
  app.add_option("--width", width, "residual-MLP width of each component");
  app.add_option("--depth", depth, "residual blocks of each component");
  app.add_option("--train-reps", train_reps);
  app.add_option("--threads", threads);
  std::vector<int> unet_dims;
  app.add_option("--unet", unet_dims,
                 "only the U-Net table, components unet1d with these down_dims (e.g. 64 128 256)");
  CLI11_PARSE(app, argc, argv);
  fdp::runtime::prepare_process(argv, {threads});
  torch::set_num_threads(fdp::runtime::thread_count());
  std::printf("threads %d, OPENBLAS_CORETYPE=%s\n\n", torch::get_num_threads(),
              std::getenv("OPENBLAS_CORETYPE") ? std::getenv("OPENBLAS_CORETYPE") : "(unset)");

  auto make_config = [&](int64_t k) {
    auto c = default_low_dim_config(obs_dim, action_dim, k);
    for (auto& comp : *c.mutable_components()) {
      comp.mutable_mlp()->set_width(width);
      comp.mutable_mlp()->set_depth(depth);
    }
    return c;
  };
  if (!unet_dims.empty()) {
    std::string dims;
    for (int d : unet_dims) dims += (dims.empty() ? "" : ",") + std::to_string(d);
    std::printf(
        "act() latency, 10 DDIM steps, batch 1, unet1d(%s) components (kernel 5, 8 groups,"
        " step embedding 256), obs %ld, action %ld, H 16\n",
        dims.c_str(), long(obs_dim), long(action_dim));
    std::printf("%-14s %11s %11s %9s %13s %13s\n", "components", "kernels ms", "LibTorch ms",
                "ratio", "kernels/K=1", "LibTorch/K=1");
    double base_on = 0, base_off = 0, all_on = 0, all_off = 0;
    // Plain variables, not a structured binding: C++17 lets no lambda capture one (clang
    // refuses it; gcc allows it).
    for (const auto& kt : {std::pair<int64_t, int64_t>{1, 0}, {4, 0}, {4, 2}}) {
      const int64_t k = kt.first, top_k = kt.second;
      auto c = default_low_dim_config(obs_dim, action_dim, k);
      for (auto& comp : *c.mutable_components()) {
        comp.clear_mlp();
        for (int d : unet_dims) comp.mutable_unet1d()->add_down_dims(d);
      }
      auto p = Policy::from_config(c);
      // Eight observations in turn, so that top-k's component set changes between requests
      // as it does in an evaluation.
      std::vector<Observation> pool(8);
      for (auto& o : pool) o.low_dim = torch::randn({1, 2, obs_dim});
      size_t next = 0;
      auto stacked = p.score_function();
      auto [on, off] = kernels_vs_torch(reps, [&] {
        return median_ms(reps / 3,
                         [&] { act_with(p, *stacked, pool[next++ % pool.size()], 1, top_k); });
      });
      if (k == 1) base_on = on, base_off = off;
      if (k == 4 && top_k == 0) all_on = on, all_off = off;
      const std::string label = top_k ? "top-2 of K=4" : "K=" + std::to_string(k);
      std::printf("%-14s %11.2f %11.2f %9.2f %13.2f %13.2f\n", label.c_str(), on, off, on / off,
                  on / base_on, off / base_off);
      if (top_k)
        std::printf("top-2 / all four: kernels %.2f, LibTorch %.2f\n", on / all_on, off / all_off);
    }
    // Start-up: what a router or an actor does before it serves (load the checkpoint, the
    // first request packs the weights).
    {
      auto c = default_low_dim_config(obs_dim, action_dim, 4);
      for (auto& comp : *c.mutable_components()) {
        comp.clear_mlp();
        for (int d : unet_dims) comp.mutable_unet1d()->add_down_dims(d);
      }
      auto p = Policy::from_config(c);
      TrainBatch b;
      b.obs.low_dim = torch::randn({8, 2, obs_dim});
      b.actions = torch::rand({8, 16, action_dim}) * 2 - 1;
      p.train_step(b);  // a checkpoint as training writes it: EMA, raw weights, moments
      const std::string path = "/tmp/fdp_bench_policy_unet_k4.pb";
      auto time_s = [](const std::function<void()>& f) {
        auto s = Clock::now();
        f();
        return std::chrono::duration<double>(Clock::now() - s).count();
      };
      const double save = time_s([&] { p.save(path); });
      std::optional<Policy> loaded;
      const double load = time_s([&] { loaded.emplace(Policy::load(path)); });
      Observation obs;
      obs.low_dim = torch::randn({1, 2, obs_dim});
      auto score = loaded->score_function();
      const double first = time_s([&] { act_with(*loaded, *score, obs, 1); });
      const double second = time_s([&] { act_with(*loaded, *score, obs, 1); });
      // What the router loads: no training state (LoadOptions), against the full load above.
      const double serving =
          time_s([&] { loaded.emplace(Policy::load(path, {.training_state = false})); });
      std::printf(
          "\nstart-up, K=4 checkpoint of these components (%.0f MB): save %.2f s, load "
          "%.2f s, load without the training state %.2f s (%.2fx), first act() %.3f s, second "
          "%.3f s\n",
          std::filesystem::file_size(path) / 1e6, save, load, serving, serving / load, first,
          second);
      std::filesystem::remove(path);
    }
    return 0;
  }

  std::printf("one component stack's denoising step (forward_prepared), mlp(w%ld,d%ld)\n",
              long(width), long(depth));
  std::printf("%-6s %-3s %14s %14s %10s\n", "batch", "K", "kernels us", "LibTorch us", "ratio");
  for (int64_t batch : {1, 2, 4, 8, 16}) {
    for (int64_t k : {1, 4}) {
      auto p = Policy::from_config(make_config(k));
      auto& stack = *p.inference_model().groups()[0].stack;
      torch::NoGradGuard ng;
      auto cond = torch::randn({batch, p.inference_model().shape().cond_dim});
      auto x = torch::randn({batch, 16, action_dim});
      auto cache = stack.prepare(cond);
      auto [on, off] = kernels_vs_torch(reps, [&] {
        return median_us(reps / 3, 20, [&] { stack.forward_prepared(x, 10, cond, cache.get()); });
      });
      std::printf("%-6ld %-3ld %14.1f %14.1f %10.2f\n", long(batch), long(k), on, off, on / off);
    }
  }

  std::printf(
      "\nact() latency, 10 DDIM steps, component mlp(w%ld,d%ld), obs %ld, action %ld, H 16\n",
      long(width), long(depth), long(obs_dim), long(action_dim));
  std::printf("%-6s %-3s %11s %11s %11s %12s %12s %10s\n", "batch", "K", "kernels ms",
              "LibTorch ms", "loop ms", "kernels/K=1", "LibTorch/K=1", "loop/K=1");
  for (int64_t batch : {1, 8}) {
    double base_on = 0, base_off = 0;
    for (int64_t k : {1, 4}) {
      auto p = Policy::from_config(make_config(k));
      Observation obs;
      obs.low_dim = torch::randn({batch, 2, obs_dim});
      auto stacked = p.score_function();
      LoopScore loop(p.inference_model());
      auto [on, off] = kernels_vs_torch(
          reps, [&] { return median_ms(reps / 3, [&] { act_with(p, *stacked, obs, 1); }); });
      const double tl = median_ms(reps, [&] { act_with(p, loop, obs, 1); });
      if (k == 1) base_on = on, base_off = off;
      std::printf("%-6ld %-3ld %11.2f %11.2f %11.2f %12.2f %12.2f %10.2f\n", long(batch), long(k),
                  on, off, tl, on / base_on, off / base_off, tl / base_on);
    }
  }

  std::printf("\ntraining step (forward, backward, AdamW, EMA), same component\n");
  std::printf("%-6s %-3s %10s %14s\n", "batch", "K", "ms/step", "K=4 / K=1");
  for (int64_t batch : {64, 256}) {
    double base = 0;
    for (int64_t k : {1, 4}) {
      auto p = Policy::from_config(make_config(k));
      TrainBatch b;
      b.obs.low_dim = torch::randn({batch, 2, obs_dim});
      b.actions = torch::rand({batch, 16, action_dim}) * 2 - 1;
      const double t = median_ms(train_reps, [&] { p.train_step(b); });
      if (k == 1) base = t;
      std::printf("%-6ld %-3ld %10.1f %14.2f\n", long(batch), long(k), t, t / base);
    }
  }

  std::printf("\nadaptation: trainable-parameter fraction (K=4 + 1 new for new-component)\n");
  std::printf("%-22s %14s %22s\n", "mode", "identity enc.", "encoder MLP [256,256]");
  for (auto mode : {AdaptMode::kRouter, AdaptMode::kRouterEncoder, AdaptMode::kNewComponent,
                    AdaptMode::kNewComponentEncoder, AdaptMode::kFull}) {
    double f[2];
    for (int e = 0; e < 2; ++e) {
      auto c = make_config(4);
      if (e == 1) {
        c.mutable_encoder()->mutable_low_dim()->add_hidden(256);
        c.mutable_encoder()->mutable_low_dim()->add_hidden(256);
      }
      auto p = Policy::from_config(c);
      f[e] = p.adapt(mode).fraction();
    }
    std::printf("%-22s %13.2f%% %21.2f%%\n", adapt_mode_name(mode).c_str(), 100 * f[0], 100 * f[1]);
  }
  return 0;
}
