// fdp_ctl against a real graph (fdp_router and four fdp_actor processes, Cyclone DDS, domain
// 151): status lists the components, freeze / unfreeze change the announced flag,
// remove-component drains an actor out of the router's live set and add-component brings a new
// one in.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <regex>

#include "common/json.h"
#include "tests/graph/graph_harness.h"

namespace fdp::testing {
namespace {

using namespace std::chrono_literals;

struct CtlRun {
  int status = -1;
  std::string out;
};

// Runs fdp_ctl with `args` plus the graph's transport flags (and `env` added to its
// environment); its whole stdout.
CtlRun ctl(const GraphPlace& place, std::vector<std::string> args,
           const std::vector<std::string>& env = {}) {
  std::vector<std::string> argv = {FDP_CTL_BIN};
  argv.insert(argv.end(), args.begin(), args.end());
  argv.insert(argv.end(), {"--dds", "cyclonedds", "--domain", std::to_string(place.domain),
                           "--topic-prefix", place.prefix});
  ChildProcess p(argv, env);
  CtlRun r;
  while (auto line = p.read_line(60s)) r.out += *line + "\n";
  auto st = p.wait(10s);
  r.status = st && WIFEXITED(*st) ? WEXITSTATUS(*st) : -1;
  return r;
}

// A log a failing assertion prints: the test's folder, and the log in it, is gone afterwards.
std::string file_text(const std::string& path) {
  std::ifstream in(path);
  return "\n--- " + path + ":\n" + std::string(std::istreambuf_iterator<char>(in), {});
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
  // The same snapshot as one JSON object, for scripts (the quickstart reads it).
  const auto js = ctl(place, {"status", "--json"});
  EXPECT_EQ(js.status, 0);
  const auto j = json::parse(js.out, "fdp_ctl status --json");
  EXPECT_EQ(j["schema"], "fdp.status");
  EXPECT_EQ(j["domain"], place.domain);
  EXPECT_EQ(j["topic_prefix"], place.prefix);
  EXPECT_EQ(j["live_components"], 4);
  ASSERT_EQ(j["components"].size(), 4u);
  EXPECT_EQ(j["components"][2]["index"], 2);
  EXPECT_EQ(j["components"][2]["state"], "serving");
  EXPECT_EQ(j["components"][2]["frozen"], false);
  ASSERT_EQ(j["routers"].size(), 1u);
  EXPECT_EQ(j["routers"][0]["statistics"]["live_components"], 4.0);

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
  // Its child must not allocate between fork and exec (fdp_ctl runs DDS threads): once, under
  // ASan, the added actor hung there and never announced.
  std::vector<std::string> env;
#ifdef FDP_ALLOC_AFTER_FORK
  env.push_back("LD_PRELOAD=" FDP_ALLOC_AFTER_FORK);
#endif
  auto add = ctl(place,
                 {"add-component", "--checkpoint", ckpt, "--component", "3", "--actor-bin",
                  FDP_ACTOR_BIN, "--log", log},
                 env);
  EXPECT_EQ(add.status, 0) << add.out << file_text(log);
  std::smatch m;
  ASSERT_TRUE(std::regex_search(add.out, m, std::regex(R"(\(pid (\d+), log)"))) << add.out;
  const pid_t added = std::stoi(m[1]);
  EXPECT_TRUE(client.wait_live(4, 60s)) << file_text(log);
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

// Nothing on the domain: the table says where it looked instead of printing empty sections.
TEST(ctl, status_of_an_empty_domain_names_the_domain_and_prefix_searched) {
  GraphPlace place{187, fmt::format("nobody{}_", getpid()), tp::Vendor::kCycloneDds,
                   tp::Vendor::kCycloneDds};
  auto st = ctl(place, {"status", "--listen-ms", "300"});
  EXPECT_EQ(st.status, 0);
  EXPECT_NE(st.out.find("nothing answered on domain 187, topic prefix '" + place.prefix + "'"),
            std::string::npos)
      << st.out;
  const auto j = json::parse(ctl(place, {"status", "--json", "--listen-ms", "300"}).out, "status");
  EXPECT_TRUE(j["components"].empty());
  EXPECT_TRUE(j["routers"].empty());
  EXPECT_EQ(j["live_components"], 0);
}

}  // namespace
}  // namespace fdp::testing
