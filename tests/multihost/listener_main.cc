// fdp_multihost_listener: a DDS participant for tests that cannot join a network namespace from
// one of their threads. Run inside a namespace; prints one line per sample heard, flushed:
//   ready
//   request <worker> <eval> <index> <attempt>     (EpisodeRequest)
//   result <worker> <eval> <index> <attempt>      (EpisodeResult)
//   heartbeat <source>                            (Statistics of a simulation worker)
// Takes the transport flags (transport/cli.h). Stops on SIGTERM/SIGINT.
#include <CLI/CLI.hpp>

#include <csignal>
#include <cstdio>
#include <mutex>

#include "common/signals.h"
#include "transport/cli.h"

namespace tp = fdp::transport;

int main(int argc, char** argv) {
  CLI::App app{"fdp_multihost_listener"};
  tp::TransportFlags dds;
  tp::add_transport_flags(app, dds);
  CLI11_PARSE(app, argc, argv);
  fdp::signals::block_termination_signals();  // before the middleware's threads exist
  std::mutex mu;  // whole lines, callbacks run on several middleware threads
  auto print = [&](const std::string& line) {
    std::lock_guard<std::mutex> lock(mu);
    std::fputs((line + "\n").c_str(), stdout);
    std::fflush(stdout);
  };
  auto participant = dds.make_participant("ctl", "listener");
  tp::ReaderCallbacks<tp::EpisodeRequest> req_cb;
  req_cb.on_data = [&](const tp::EpisodeRequest& r, const tp::SampleInfo& info) {
    if (info.valid_data)
      print(fmt::format("request {} {} {} {}", r.worker_id, r.eval_id, r.episode_index, r.attempt));
  };
  tp::ReaderCallbacks<tp::EpisodeResult> res_cb;
  res_cb.on_data = [&](const tp::EpisodeResult& r, const tp::SampleInfo& info) {
    if (info.valid_data)
      print(fmt::format("result {} {} {} {}", r.worker_id, r.eval_id, r.episode_index, r.attempt));
  };
  tp::ReaderCallbacks<tp::Statistics> stats_cb;
  stats_cb.on_data = [&](const tp::Statistics& s, const tp::SampleInfo& info) {
    if (info.valid_data && s.source_id.rfind("sim", 0) == 0) print("heartbeat " + s.source_id);
  };
  auto requests = participant->create_reader<tp::EpisodeRequest>(req_cb);
  auto results = participant->create_reader<tp::EpisodeResult>(res_cb);
  auto stats = participant->create_reader<tp::Statistics>(stats_cb);
  print("ready");
  while (!fdp::signals::wait_for_termination(std::chrono::milliseconds(200))) {
  }
  return 0;
}
