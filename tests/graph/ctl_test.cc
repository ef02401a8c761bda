// fdp_ctl against a real graph (fdp_router and four fdp_actor processes, Cyclone DDS, domain
// 151): status lists the components, freeze / unfreeze change the announced flag,
// remove-component drains an actor out of the router's live set and add-component brings a new
// one in.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <regex>

#include "tests/graph/graph_harness.h"

namespace fdp::testing {
namespace {

using namespace std::chrono_literals;

struct CtlRun {
  int status = -1;
  std::string out;
};

// Runs fdp_ctl with `args` plus the graph's transport flags; its whole stdout.
CtlRun ctl(const GraphPlace& place, std::vector<std::string> args) {
  std::vector<std::string> argv = {FDP_CTL_BIN};
  argv.insert(argv.end(), args.begin(), args.end());
  argv.insert(argv.end(), {"--dds", "cyclonedds", "--domain", std::to_string(place.domain),
                           "--topic-prefix", place.prefix});
  ChildProcess p(argv);
  CtlRun r;
  while (auto line = p.read_line(60s)) r.out += *line + "\n";
  auto st = p.wait(10s);
  r.status = st && WIFEXITED(*st) ? WEXITSTATUS(*st) : -1;
  return r;
}

TEST(ctl, status_freeze_remove_and_add_a_component) {
  const auto dir = std::filesystem::temp_directory_path() / fmt::format("fdp_ctl_{}", getpid());
  std::filesystem::create_directories(dir);
  const auto ckpt = (dir / "k4.pb").string();
  write_test_checkpoint(ckpt, 4, 5);
  GraphPlace place{151, fmt::format("t{}_", getpid()), tp::Vendor::kCycloneDds,
                   tp::Vendor::kCycloneDds};
  Graph g({FDP_ROUTER_BIN, FDP_ACTOR_BIN}, place, ckpt);
  g.start(4);
  GraphClient client(tp::Vendor::kCycloneDds, place.domain, place.prefix);
  ASSERT_TRUE(client.wait_live(4, 60s));

  auto st = ctl(place, {"status"});
  EXPECT_EQ(st.status, 0);
  EXPECT_NE(st.out.find("components: 4 live"), std::string::npos) << st.out;
  EXPECT_NE(st.out.find("4/4 live components"), std::string::npos) << st.out;

  auto fr = ctl(place, {"freeze", "1"});
  EXPECT_EQ(fr.status, 0) << fr.out;
  st = ctl(place, {"status"});
  EXPECT_TRUE(std::regex_search(st.out, std::regex(R"(\n +1 +serving .* yes )"))) << st.out;
  EXPECT_EQ(ctl(place, {"unfreeze", "1"}).status, 0);
  EXPECT_EQ(ctl(place, {"freeze", "7"}).status, 1);  // nobody serves component 7

  auto rm = ctl(place, {"remove-component", "3"});
  EXPECT_EQ(rm.status, 0) << rm.out;
  EXPECT_TRUE(client.wait_live(3, 60s));
  auto gone = g.actor(3)->wait(60s);  // the actor drained and exited by itself
  ASSERT_TRUE(gone);
  EXPECT_TRUE(WIFEXITED(*gone) && WEXITSTATUS(*gone) == 0);

  const auto log = (dir / "actor3.log").string();
  auto add = ctl(place, {"add-component", "--checkpoint", ckpt, "--component", "3", "--actor-bin",
                         FDP_ACTOR_BIN, "--log", log});
  EXPECT_EQ(add.status, 0) << add.out;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(add.out, m, std::regex(R"(\(pid (\d+), log)"))) << add.out;
  const pid_t added = std::stoi(m[1]);
  EXPECT_TRUE(client.wait_live(4, 60s));
  auto reply = client.act(random_observation(3), {2, 22}, 9);
  ASSERT_TRUE(reply);
  EXPECT_EQ(reply->status, tp::Status::kOk) << reply->error;
  EXPECT_EQ(reply->components_used.size(), 4u);
  EXPECT_FALSE(reply->degraded);
  // Elsewhere: only the command line.
  auto other = ctl(place, {"add-component", "--checkpoint", ckpt, "--component", "3", "--host",
                           "some-other-host"});
  EXPECT_EQ(other.status, 0);
  EXPECT_NE(other.out.find("run on some-other-host:"), std::string::npos) << other.out;
  kill(added, SIGKILL);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace fdp::testing
