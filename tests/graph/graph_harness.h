#pragma once
// A real fdp graph for tests and benchmarks: fdp_router and fdp_actor child processes over real
// DDS, a client participant in this process, and checkpoints written by the policy library.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "fdp/policy_config.pb.h"
#include "tests/transport/child_process.h"
#include "transport/participant.h"

namespace fdp::testing {
namespace tp = fdp::transport;

struct GraphBinaries {
  std::string router, actor;
};

// Writes a K-component low-dim checkpoint (obs 22, action 4) with a fitted normaliser and a few
// training steps, so that weights, EMA and normaliser are all non-trivial. `image_side` > 0:
// an image policy that also sees RGB frames of that side (cropped by 2 pixels).
void write_test_checkpoint(const std::string& path, int64_t components, uint64_t seed = 1,
                           int64_t width = 128, int64_t image_side = 0);
// The same for any config (e.g. a shipped one): initialised from `seed`, normaliser fitted to
// random data, three training steps (random frames of the crop size for an image policy).
void write_checkpoint_from_config(const std::string& path, pb::PolicyConfig config,
                                  uint64_t seed = 1);

// Where a graph lives: vendor per process, domain, topic prefix.
struct GraphPlace {
  int domain = 0;
  std::string prefix;
  tp::Vendor router_vendor = tp::Vendor::kCycloneDds;
  tp::Vendor actor_vendor = tp::Vendor::kCycloneDds;
  bool fastdds_shm = false;  // Fast DDS processes also get --dds-shm
};

class Graph {
 public:
  // `secure_dir`: every process gets --secure with it (DDS-Security PKI from make_pki.sh).
  Graph(GraphBinaries bin, GraphPlace place, std::string checkpoint, std::string secure_dir = "");
  ~Graph();

  // The router, then actors 0..actors-1.
  void start(int actors, std::vector<std::string> router_extra = {});
  void start_router(std::vector<std::string> extra = {});
  void start_actor(int64_t component, std::vector<std::string> extra = {});
  void kill_actor(int64_t component, int signal);
  void stop_router();  // SIGTERM, then wait
  void stop_all();     // SIGTERM, then wait
  ChildProcess* actor(int64_t component);
  ChildProcess* router() { return router_.get(); }
  const GraphPlace& place() const { return place_; }

 private:
  std::vector<std::string> common_args(tp::Vendor v) const;
  GraphBinaries bin_;
  GraphPlace place_;
  std::string checkpoint_;
  std::string secure_dir_;
  std::unique_ptr<ChildProcess> router_;
  std::map<int64_t, std::unique_ptr<ChildProcess>> actors_;
};

// A participant of this process on the graph's topics; with `secure_dir`, secure as `role`
// (each role's grant carries different topics; Cyclone takes one identity per domain and
// process).
std::shared_ptr<tp::Participant> graph_participant(tp::Vendor vendor, const GraphPlace& place,
                                                   const std::string& secure_dir = "",
                                                   const std::string& role = "");

// A client of the router service (what a simulation worker does), plus a statistics listener.
class GraphClient {
 public:
  // `secure_dir`: DDS-Security as the sim role (a client's grant: requests out, replies and
  // statistics in). `shared_memory`: Fast DDS's shared-memory transport too (--dds-shm).
  GraphClient(tp::Vendor vendor, int domain, const std::string& prefix,
              const std::string& client_id = "test-client", const std::string& secure_dir = "",
              bool shared_memory = false);
  // Deletes the endpoints (waiting out their callbacks) before the state those callbacks use.
  ~GraphClient();
  GraphClient(const GraphClient&) = delete;
  GraphClient& operator=(const GraphClient&) = delete;

  // Sends one request and waits for its reply; nullopt on timeout.
  std::optional<tp::ActionReply> act(const std::vector<float>& observation,
                                     std::vector<uint32_t> dims, uint64_t seed, uint32_t top_k = 0,
                                     uint32_t task_id = 0,
                                     std::chrono::milliseconds timeout = std::chrono::seconds(20));
  // Sends without waiting; returns the request id.
  uint64_t send(const tp::ActionRequest& request);
  std::optional<tp::ActionReply> wait_reply(uint64_t request_id, std::chrono::milliseconds timeout);

  // Latest statistics of a source whose id starts with `prefix` ("router", "actor2").
  std::optional<std::map<std::string, double>> stats(const std::string& source_prefix);
  // Forgets the statistics heard so far (e.g. after restarting the router).
  void forget_stats();
  // Waits until a request of ours has made the round trip through the router (see
  // wait_round_trip), then until the router reports `n` live components.
  bool wait_live(int n, std::chrono::milliseconds timeout);
  // Waits until a request of ours has made the round trip through the router.
  bool wait_router(std::chrono::milliseconds timeout);
  // Discovery runs per endpoint pair, so our endpoints having matched says nothing about the
  // router's reply writer having matched our reply reader. This sends probes (malformed requests,
  // answered at once with kBadRequest and counted in the router's "bad_requests") until one is
  // answered: only then is the first real request's reply sure to reach us.
  bool wait_round_trip(std::chrono::milliseconds timeout);
  // Waits for a statistics sample of `source_prefix` satisfying `pred`; the last sample heard
  // (or nullopt) when none does within `timeout`.
  std::optional<std::map<std::string, double>> wait_stats(
      const std::string& source_prefix,
      const std::function<bool(const std::map<std::string, double>&)>& pred,
      std::chrono::milliseconds timeout);
  tp::Participant& participant() { return *participant_; }

 private:
  std::string client_id_;
  uint64_t next_id_ = 1;
  std::shared_ptr<tp::Participant> participant_;
  tp::Writer<tp::ActionRequest> requests_;
  tp::Reader<tp::ActionReply> replies_reader_;
  tp::Reader<tp::Statistics> stats_reader_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::map<uint64_t, tp::ActionReply> replies_;
  std::map<std::string, std::map<std::string, double>> stats_;
};

// A client thread sending requests one after another, recording every reply.
class RequestStream {
 public:
  struct Record {
    std::chrono::steady_clock::time_point sent, answered;
    bool ok = false, degraded = false;
    size_t used = 0;
    std::vector<uint32_t> components;
    std::vector<uint64_t> versions;
    std::string error;
  };
  explicit RequestStream(GraphClient& client);
  ~RequestStream();
  void finish();
  std::vector<Record> snapshot();
  // Polls the records until `pred` holds (true) or `timeout` passes (false).
  bool wait_for(const std::function<bool(const std::vector<Record>&)>& pred,
                std::chrono::milliseconds timeout);

 private:
  GraphClient& client_;
  std::atomic<bool> stop_{false};
  std::mutex mutex_;
  std::vector<Record> records_;
  std::thread worker_;
};

// A random observation history [2, 22] (the low-dim layout's size), deterministic in `seed`.
std::vector<float> random_observation(uint64_t seed);

}  // namespace fdp::testing
