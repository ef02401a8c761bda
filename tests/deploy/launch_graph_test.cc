// fdp_launch running a real graph: fdp_router and two fdp_actor processes over Cyclone DDS, a
// probe gated on the router reporting 2 live components, a request answered through the graph,
// and a clean SIGINT shutdown. Domain 112 (tests/graph uses 100-111), a per-process prefix.
// The shipped one_host.pbtxt in secure mode, as the README runs it (make_pki.sh, --set
// secure=..., fdp_ctl status --secure): domain 206.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>

#include "tests/deploy/launch_harness.h"
#include "tests/graph/graph_harness.h"
#include "tests/transport/pki.h"

namespace fdp::testing {
namespace {

using namespace std::chrono_literals;

TEST(launch_graph, RouterAndActorsServeAndStopCleanly) {
  become_subreaper();
  ScratchDir dir;
  const std::string checkpoint = dir.path() + "/k2.pb";
  write_test_checkpoint(checkpoint, 2);
  const int domain = 112;
  const std::string prefix = fmt::format("launch{}_", getpid());
  const std::string graph = fmt::format(R"(
parameter {{ name: "checkpoint" value: "{}" }}
dds {{ vendor: "cyclonedds" domain: {} topic_prefix: "{}" }}
process {{ name: "router" role: ROUTER binary: "{}" arg: "--checkpoint" arg: "${{checkpoint}}" }}
process {{ name: "actor" role: ACTOR binary: "{}" count: 2
          arg: "--checkpoint" arg: "${{checkpoint}}" arg: "--component" arg: "${{index}}"
          start_after {{ ready: "router" }} }}
process {{ name: "probe" role: OTHER binary: "/bin/sh" arg: "-c" arg: "echo open; exec sleep 60"
          start_after {{ live_components: 2 timeout_s: 60 }} }}
)",
                                        checkpoint, domain, prefix, FDP_ROUTER_BIN, FDP_ACTOR_BIN);
  Launcher l(FDP_LAUNCH_BIN, {dir.write("graph.pbtxt", graph), "--grace-s", "10"});
  ASSERT_TRUE(l.wait_for("[router.0] ready router", 60s));
  ASSERT_TRUE(l.wait_for("[actor.0] ready actor0", 60s));
  ASSERT_TRUE(l.wait_for("[actor.1] ready actor1", 60s));
  ASSERT_TRUE(l.wait_for("[probe.0] open", 30s));
  ASSERT_TRUE(l.wait_for("launched 4 processes", 5s));
  // The actors started only after the router's ready line.
  const auto& lines = l.lines();
  const auto at = [&](const std::string& p) {
    return std::find_if(lines.begin(), lines.end(),
                        [&](const std::string& s) { return s.rfind(p, 0) == 0; }) -
           lines.begin();
  };
  EXPECT_LT(at("[router.0] ready"), at("started actor.0"));

  GraphClient client(tp::Vendor::kCycloneDds, domain, prefix);
  ASSERT_TRUE(client.wait_router(20s));
  auto reply = client.act(random_observation(1), {2, 22}, 1);
  ASSERT_TRUE(reply);
  EXPECT_EQ(reply->status, tp::Status::kOk) << reply->error;
  EXPECT_EQ(reply->components_used.size(), 2u);

  const auto pids = l.all_pids();
  ASSERT_EQ(pids.size(), 4u);
  l.signal(SIGINT);
  EXPECT_EQ(l.wait_exit(20s), 0);
  for (pid_t p : pids) EXPECT_FALSE(process_alive(p)) << p;
}

TEST(launch_graph, TheShippedGraphInSecureModeAsTheReadmeRunsIt) {
  become_subreaper();
  ScratchDir dir;
  const std::string pki = dir.path() + "/pki";
  ASSERT_TRUE(make_pki(pki));
  const std::string checkpoint = dir.path() + "/k2.pb";
  write_test_checkpoint(checkpoint, 2);
  const int domain = 206;  // one_host.pbtxt takes its domain from FDP_DDS_DOMAIN
  setenv("FDP_DDS_DOMAIN", std::to_string(domain).c_str(), 1);
  Launcher l(FDP_LAUNCH_BIN,
             {std::string(FDP_SOURCE_DIR) + "/deploy/graphs/one_host.pbtxt", "--set",
              "checkpoint=" + checkpoint, "--set", "K=2", "--set", "secure=" + pki, "--set",
              "learner_key=" + pki + "/learner_signing.pub", "--grace-s", "10"});
  // The workers are gated on the router reporting 2 live components, which the launcher hears
  // with its own identity: they start only if every process is secure and matched.
  ASSERT_TRUE(l.wait_for("started sim.0", 120s));
  const std::string status = dir.path() + "/status.txt";
  ASSERT_EQ(std::system((std::string(FDP_CTL_BIN) + " status --secure " + pki + " > " + status +
                         " 2>/dev/null")
                            .c_str()),
            0);
  const auto lines = read_lines(status);
  ASSERT_FALSE(lines.empty());
  EXPECT_EQ(lines[0], fmt::format("components: 2 live on domain {}", domain));
  GraphClient client(tp::Vendor::kFastDds, domain, "", "secure-client", pki);
  ASSERT_TRUE(client.wait_router(30s));
  auto reply = client.act(random_observation(1), {2, 22}, 1);
  ASSERT_TRUE(reply);
  EXPECT_EQ(reply->status, tp::Status::kOk) << reply->error;
  EXPECT_EQ(reply->components_used.size(), 2u);
  // Without an identity, nothing answers.
  GraphClient plain(tp::Vendor::kFastDds, domain, "", "plain-client");
  EXPECT_FALSE(plain.act(random_observation(2), {2, 22}, 2, 0, 0, 3s));
  l.signal(SIGINT);
  EXPECT_EQ(l.wait_exit(30s), 0);
  unsetenv("FDP_DDS_DOMAIN");
}

}  // namespace
}  // namespace fdp::testing
