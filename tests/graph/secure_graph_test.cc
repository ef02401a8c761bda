// A graph in secure mode: fdp_router and fdp_actor processes with DDS-Security (identities,
// permissions and keys from deploy/security/make_pki.sh) answer as act() does; a participant
// without an identity is not answered; actors and router started with --learner-key take only
// parameter versions the learner signed. Domains 204-205.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <condition_variable>
#include <cstdlib>
#include <filesystem>
#include <mutex>

#include "learner/parameter_publisher.h"
#include "policy/model.h"
#include "policy/policy.h"
#include "tests/graph/graph_harness.h"
#include "tests/transport/pki.h"
#include "transport/module_signature.h"

#ifndef FDP_ROUTER_BIN
#error "FDP_ROUTER_BIN and FDP_ACTOR_BIN must name the executables"
#endif

namespace fdp::testing {
namespace {

using namespace std::chrono_literals;
using tp::Vendor;
namespace fs = std::filesystem;

const GraphBinaries kBin{FDP_ROUTER_BIN, FDP_ACTOR_BIN};

struct Fixture {
  std::string dir = fs::temp_directory_path() / fmt::format("fdp_secure_graph_{}", getpid());
  std::string pki = dir + "/pki";
  std::string checkpoint = dir + "/k4.pb";
  std::string other = dir + "/k4_other.pb";
  Fixture() {
    fs::remove_all(dir);
    fs::create_directories(dir);
    if (!make_pki(pki)) ADD_FAILURE() << "make_pki.sh failed for " << pki;
    write_test_checkpoint(checkpoint, 4, 1);
    write_test_checkpoint(other, 4, 2);  // same architecture, other weights
  }
  ~Fixture() { fs::remove_all(dir); }
};

double max_diff(const std::vector<float>& got, const torch::Tensor& want) {
  auto w = want.contiguous();
  double worst = got.size() == size_t(w.numel()) ? 0 : 1e9;
  for (size_t i = 0; i < got.size() && i < size_t(w.numel()); ++i) {
    worst = std::max(worst, std::abs(double(got[i]) - double(w.data_ptr<float>()[i])));
  }
  return worst;
}

struct Mix {
  Vendor router, actors;
  int index;
};

class secure_graph : public ::testing::TestWithParam<Mix> {};

TEST_P(secure_graph, answers_equal_act_and_only_signed_versions_are_taken) {
  const Mix mix = GetParam();
  Fixture f;
  GraphPlace place{204 + mix.index, fmt::format("sg{}_", getpid()), mix.router, mix.actors};
  const std::string key = f.pki + "/learner_signing.pub";
  Graph g(kBin, place, f.checkpoint, f.pki);
  g.start_router({"--step-deadline-ms", "5000", "--learner-key", key});
  for (int c = 0; c < 4; ++c) g.start_actor(c, {"--learner-key", key});
  // One identity at a time in this process: Cyclone DDS takes one per domain and process.
  {
    GraphClient client(mix.actors, place.domain, place.prefix, "secure-client", f.pki);
    ASSERT_TRUE(client.wait_live(4, 90s)) << "the secure router never reported 4 live components";
    auto reference = policy::Policy::load(f.checkpoint);
    for (uint64_t r = 0; r < 2; ++r) {
      const auto obs = random_observation(300 + r);
      auto reply = client.act(obs, {2, 22}, 11 + r);
      ASSERT_TRUE(reply) << "request " << r << " unanswered";
      ASSERT_EQ(reply->status, tp::Status::kOk) << reply->error;
      EXPECT_FALSE(reply->degraded) << reply->error;
      policy::Observation ob;
      ob.low_dim = torch::tensor(obs).reshape({1, 2, 22});
      auto want = reference.act(ob, 11 + r);
      EXPECT_LE(max_diff(reply->actions, want.actions), 1e-5);
    }
  }
  {
    // A client without an identity is not answered.
    GraphClient plain(mix.actors, place.domain, place.prefix, "plain-client");
    EXPECT_FALSE(plain.act(random_observation(1), {2, 22}, 1, 0, 0, 3s));
  }
  auto update = policy::Policy::load(f.other).inference_module(policy::component_module(3));
  update.param_version = 2000;
  {
    // The learner role streams component 3: unsigned first (refused), then signed (taken).
    auto p = graph_participant(mix.actors, place, f.pki, "learner");
    std::mutex mutex;
    std::condition_variable cv;
    uint64_t announced = 0;
    tp::ReaderCallbacks<tp::ComponentAnnouncement> cb;
    cb.on_data = [&](const tp::ComponentAnnouncement& a, const tp::SampleInfo& info) {
      if (!info.valid_data || a.component_index != 3) return;
      std::lock_guard<std::mutex> lock(mutex);
      announced = a.parameter_version;
      cv.notify_all();
    };
    auto announcements = p->create_reader<tp::ComponentAnnouncement>(cb);
    learner::ParameterPublisher unsigned_publisher(p);
    ASSERT_TRUE(unsigned_publisher.wait_for_subscribers(5, 30s));
    unsigned_publisher.send(update);
    {
      std::unique_lock<std::mutex> lock(mutex);
      EXPECT_FALSE(cv.wait_for(lock, 3s, [&] { return announced == 2000; }))
          << "actor 3 took an unsigned version";
    }
    learner::ParameterPublisher publisher(p,
                                          tp::ModuleSigner::load(f.pki + "/learner_signing.key"));
    // A new chunk writer: volatile, so wait until the router and actors match it.
    ASSERT_TRUE(publisher.wait_for_subscribers(5, 30s));
    publisher.send(update);
    std::unique_lock<std::mutex> lock(mutex);
    EXPECT_TRUE(cv.wait_for(lock, 15s, [&] { return announced == 2000; }))
        << "actor 3 never announced the signed version";
  }
  GraphClient client(mix.actors, place.domain, place.prefix, "secure-client", f.pki);
  auto s = client.wait_stats(
      "actor3",
      [](const auto& s) { return s.count("updates_applied") && s.at("updates_applied") == 1; },
      15s);
  ASSERT_TRUE(s);
  EXPECT_EQ(s->at("updates_applied"), 1);
  EXPECT_EQ(s->at("updates_rejected"), 1) << "the unsigned version was not refused";
  EXPECT_EQ(s->at("parameter_version"), 2000);
  g.stop_all();
}

const Mix kMixes[] = {{Vendor::kFastDds, Vendor::kFastDds, 0},
                      {Vendor::kCycloneDds, Vendor::kCycloneDds, 1}};
INSTANTIATE_TEST_SUITE_P(mixes, secure_graph, ::testing::ValuesIn(kMixes),
                         [](const ::testing::TestParamInfo<Mix>& i) {
                           return i.param.router == Vendor::kFastDds ? std::string("fast")
                                                                     : "cyclone";
                         });

}  // namespace
}  // namespace fdp::testing
