#pragma once
// fdp_sim's subcommands, one file each: main.cc parses the command line into these arguments
// and calls one of them; each returns the exit code.
#include <cstdint>
#include <string>

#include "data/provenance.h"
#include "sim_worker/evaluate.h"
#ifdef FDP_SIM_HAS_ROUTER
#include "sim_worker/remote/router_eval.h"
#include "transport/cli.h"
#endif

namespace fdp::sim::cli {

// --video, --sheet, --video-size WxH, --camera.
struct FilmArgs {
  std::string video, sheet, size = "256x192", camera;
  VideoRequest request() const;  // the size parsed
};

// fdp_sim tasks [--sheet PNG]
int tasks(const std::string& tasks_dir, const std::string& sheet);

struct CollectArgs {
  std::string task, out, strategy = "mixed", images, camera;
  int episodes = 10, threads = 0, steps_after_success = 10;
  uint64_t seed = 0;
  bool keep_failures = false;
  double valid_fraction = 0.1;
};
// fdp_sim collect: --task all writes one file per task into the folder --out.
int collect(const CollectArgs& args, const std::string& tasks_dir);

struct ReplayArgs {
  std::string file;
  int demo = 0;
  FilmArgs film;
};
// fdp_sim replay: exit 0 when the demo re-simulates bit for bit, else 2.
int replay(const ReplayArgs& args, const std::string& tasks_dir);

struct EvalArgs {
  std::string task, policy = "scripted", strategy = "mixed", trained_on, json;
  int episodes = 10, threads = 0, execute = 0, open_loop = 0, trace_every = 0;
  uint64_t seed = data::kFirstEvalSeed;
  double control_hz = 0;
  FilmArgs film;  // its camera is also the one --images renders
#ifdef FDP_SIM_HAS_ROUTER
  transport::TransportFlags dds;
  remote::RouterEvalFlags router;
#endif
};
// fdp_sim eval: scripted policies in process, or `router` (the router service over DDS).
int eval(EvalArgs& args, const std::string& tasks_dir);

#ifdef FDP_SIM_HAS_ROUTER
struct WorkerArgs {
  transport::TransportFlags dds;
  remote::RouterEvalFlags router;
  std::string camera;
};
// fdp_sim worker: serves fdp_ctl eval's episodes until SIGINT/SIGTERM.
int worker(WorkerArgs& args, const std::string& tasks_dir);
#endif

}  // namespace fdp::sim::cli
