// fdp_bench_images: what seeing images costs a served policy, against the low-dim policy in the
// same run. Both are the shipped configs (learner/configs/fdp_k4.pbtxt and fdp_k4_image.pbtxt:
// 64x64 frames), randomly initialised (the cost does not depend on the weights):
//   1. encoder time per request (policy.encode at batch 1: CNN on 2 frames vs the low-dim path);
//   2. payload bytes per ActionRequest (observation, frames);
//   3. in-process act() and the graph's (fdp_router + 4 fdp_actor, Cyclone DDS) latency p50;
//   4. the router's peak resident memory serving each.
// Domains 136-137. Prints markdown; docs/bench_images.md holds the latest output.
#include <torch/torch.h>
#include <unistd.h>
#include <CLI/CLI.hpp>

#include <cstdio>
#include <filesystem>
#include <random>
#include <thread>

#include "common/runtime_env.h"
#include "common/stats.h"
#include "policy/config.h"
#include "policy/policy.h"
#include "tests/graph/graph_harness.h"

namespace {
using namespace fdp::testing;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

double us_since(Clock::time_point t) {
  return std::chrono::duration<double, std::micro>(Clock::now() - t).count();
}

struct Cell {
  double encode = 0, act = 0, graph = 0, router_rss = 0;
  size_t bytes = 0;
};

tp::ActionRequest request(const fdp::policy::Policy& p, int i) {
  tp::ActionRequest r;
  r.observation = random_observation(i);
  r.observation_dims = {2, 22};
  r.seed = i;
  if (p.config().encoder().has_image()) {
    const auto& im = p.config().encoder().image();
    std::mt19937 gen(i);
    r.image.resize(size_t(2) * im.height() * im.width() * 3);
    for (auto& b : r.image) b = static_cast<uint8_t>(gen());
    r.image_dims = {2, uint32_t(im.height()), uint32_t(im.width()), 3};
  }
  return r;
}

fdp::policy::Observation observation(const tp::ActionRequest& r, const fdp::policy::Policy& p) {
  fdp::policy::Observation ob;
  ob.low_dim = torch::tensor(r.observation).reshape({1, 2, 22});
  ob.task_id = torch::zeros({1}, torch::kInt64);
  if (!r.image.empty()) {
    const auto& im = p.config().encoder().image();
    ob.image = torch::tensor(std::vector<uint8_t>(r.image.begin(), r.image.end()))
                   .reshape({1, 2, im.height(), im.width(), 3})
                   .permute({0, 1, 4, 2, 3})
                   .contiguous();
  }
  return ob;
}

Cell measure(const std::string& ckpt, int domain, int iterations) {
  Cell c;
  auto local = fdp::policy::Policy::load(ckpt);
  fdp::RecentSamples encode, act, graph;
  {
    torch::NoGradGuard no_grad;
    for (int i = 0; i < iterations + 20; ++i) {
      const auto r = request(local, i);
      const auto ob = observation(r, local);
      auto t0 = Clock::now();
      local.encode(ob);
      if (i >= 20) encode.add(us_since(t0));
      t0 = Clock::now();
      local.act(ob, i);
      if (i >= 20) act.add(us_since(t0));
      c.bytes = r.observation.size() * sizeof(float) + r.image.size();
    }
  }
  const GraphBinaries bin{FDP_ROUTER_BIN, FDP_ACTOR_BIN};
  GraphPlace place{domain, "bi" + std::to_string(getpid()) + "_", tp::Vendor::kCycloneDds,
                   tp::Vendor::kCycloneDds};
  Graph g(bin, place, ckpt);
  g.start(4, {"--step-deadline-ms", "2000"});
  GraphClient client(tp::Vendor::kCycloneDds, place.domain, place.prefix, "bench-images");
  if (!client.wait_live(4, 60s)) throw std::runtime_error(ckpt + ": graph not live");
  for (int i = 0; i < iterations + 10; ++i) {
    auto r = request(local, i);
    r.task_id = 0;
    const auto t0 = Clock::now();
    auto reply = client.wait_reply(client.send(r), 20s);
    if (!reply || reply->status != tp::Status::kOk || reply->degraded) {
      std::fprintf(stderr, "request %d failed: %s\n", i, reply ? reply->error.c_str() : "timeout");
      continue;
    }
    if (i >= 10) graph.add(us_since(t0));
  }
  std::this_thread::sleep_for(1200ms);  // a statistics sample after the requests
  if (auto s = client.stats("router")) c.router_rss = (*s)["peak_rss_mb"];
  c.encode = encode.percentile(0.5);
  c.act = act.percentile(0.5);
  c.graph = graph.percentile(0.5);
  return c;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"fdp_bench_images: image vs low-dim policy, in process and through the graph"};
  int iterations = 100;
  app.add_option("--iterations", iterations, "requests per measurement");
  CLI11_PARSE(app, argc, argv);
  fdp::runtime::prepare_process(argv, {1});
  torch::set_num_threads(1);
  const auto dir = std::filesystem::temp_directory_path();
  const std::string low = dir / ("fdp_bench_images_low_" + std::to_string(getpid()) + ".pb");
  const std::string img = dir / ("fdp_bench_images_img_" + std::to_string(getpid()) + ".pb");
  const std::string configs = FDP_SOURCE_DIR "/learner/configs/";
  write_checkpoint_from_config(low, fdp::policy::load_config(configs + "fdp_k4.pbtxt"));
  write_checkpoint_from_config(img, fdp::policy::load_config(configs + "fdp_k4_image.pbtxt"));
  std::printf(
      "shipped configs fdp_k4 (low-dim) and fdp_k4_image (64x64 frames), batch 1, "
      "1 thread per process, medians of %d requests\n\n",
      iterations);
  const Cell a = measure(low, 136, iterations);
  const Cell b = measure(img, 137, iterations);
  std::printf("| | low-dim | images | images / low-dim |\n|---|---:|---:|---:|\n");
  std::printf("| encoder per request (in process), us | %.0f | %.0f | %.1fx |\n", a.encode,
              b.encode, b.encode / a.encode);
  std::printf("| request payload, bytes | %zu | %zu | %.0fx |\n", a.bytes, b.bytes,
              double(b.bytes) / double(a.bytes));
  std::printf("| act() in process, us | %.0f | %.0f | %.2fx |\n", a.act, b.act, b.act / a.act);
  std::printf("| graph latency (Cyclone, router + 4 actors), us | %.0f | %.0f | %.2fx |\n", a.graph,
              b.graph, b.graph / a.graph);
  std::printf("| router peak resident memory, MB | %.0f | %.0f | %.2fx |\n", a.router_rss,
              b.router_rss, b.router_rss / a.router_rss);
  std::filesystem::remove(low);
  std::filesystem::remove(img);
  return 0;
}
