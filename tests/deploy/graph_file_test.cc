// Graph files: the shipped graphs parse; every bad input names the file, the line and the value.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>

#include "common/error.h"
#include "deploy/launcher/graph_file.h"
#include "deploy/launcher/supervisor.h"

namespace fl = fdp::launch;

namespace {

// The message of the InputError that parsing `text` throws ("" if none).
std::string error_of(const std::string& text, const fl::Overrides& overrides = {}) {
  try {
    fl::GraphFile::parse(text, "g.pbtxt", overrides);
  } catch (const fdp::InputError& e) {
    return e.what();
  }
  return "";
}

const char* kSh = R"(role: OTHER binary: "/bin/sh")";

std::string proc(const std::string& name, const std::string& extra = "") {
  return "process { name: \"" + name + "\" " + kSh + " " + extra + " }\n";
}

}  // namespace

TEST(launch_graph_file, ShippedGraphsParse) {
  for (const char* name : {"one_host", "mixed_vendors", "three_hosts"}) {
    SCOPED_TRACE(name);
    const std::string path = std::string(FDP_SOURCE_DIR) + "/deploy/graphs/" + name + ".pbtxt";
    const auto g = fl::GraphFile::load(path);
    ASSERT_NE(g.find("router"), nullptr);
    ASSERT_NE(g.find("actor"), nullptr);
    ASSERT_NE(g.find("sim"), nullptr);
    EXPECT_EQ(g.find("actor")->count, 4);
    EXPECT_EQ(g.find("sim")->count, 4);
    EXPECT_EQ(g.find("sim")->gate.live_components, 4);
    EXPECT_EQ(g.exit_with(), "");  // long-lived: fdp_ctl eval drives the workers
    ASSERT_FALSE(g.find("sim")->instances[0].args.empty());
    EXPECT_EQ(g.find("sim")->instances[0].args[0], "worker");
    const auto& a2 = g.find("actor")->instances[2];
    ASSERT_GE(a2.args.size(), 4u);
    EXPECT_EQ(a2.args[0], "--checkpoint");
    EXPECT_EQ(a2.args[1], "fdp.pb");
    EXPECT_EQ(a2.args[3], "2");
  }
}

TEST(launch_graph_file, ThreeHostsSplitsByHost) {
  const auto g =
      fl::GraphFile::load(std::string(FDP_SOURCE_DIR) + "/deploy/graphs/three_hosts.pbtxt",
                          {{"K", "2"}, {"h3_addr", "192.168.1.3"}});
  fl::LaunchOptions o;
  std::map<std::string, size_t> per_host;
  for (const char* h : {"h1", "h2", "h3", "elsewhere"}) {
    o.host = h;
    per_host[h] = fl::plan(g, o, /*strict=*/false).size();
  }
  EXPECT_EQ(per_host["h1"], 1u);
  EXPECT_EQ(per_host["h2"], 2u);
  EXPECT_EQ(per_host["h3"], 4u);
  EXPECT_EQ(per_host["elsewhere"], 0u);
  const auto& sim = g.find("sim")->instances[0];
  EXPECT_EQ(sim.dds.profile, "multi-interface");
  EXPECT_EQ(sim.dds.interfaces, std::vector<std::string>{"192.168.1.3"});
  EXPECT_EQ(sim.dds.peers.size(), 3u);
  EXPECT_EQ(g.find("sim")->gate.live_components, 2);
}

TEST(launch_graph_file, MixedVendorsOverridePerProcess) {
  const auto g =
      fl::GraphFile::load(std::string(FDP_SOURCE_DIR) + "/deploy/graphs/mixed_vendors.pbtxt");
  EXPECT_EQ(g.find("router")->instances[0].dds.vendor, "cyclonedds");
  EXPECT_EQ(g.find("actor")->instances[0].dds.vendor, "fastdds");
  EXPECT_EQ(g.find("actor")->instances[0].dds.topic_prefix, "mixed_");
}

TEST(launch_graph_file, SecureModeReachesEveryProcessOnOneVendor) {
  const auto g = fl::GraphFile::parse(R"(
parameter { name: "pki" value: "/etc/fdp/pki" }
dds { vendor: "cyclonedds" secure: "${pki}" }
process { name: "a" role: ROUTER binary: "/bin/sh" }
process { name: "b" role: ACTOR binary: "/bin/sh" dds { topic_prefix: "x_" } }
)",
                                      "g.pbtxt");
  for (const char* name : {"a", "b"}) {
    const auto& in = g.find(name)->instances[0];
    EXPECT_EQ(in.dds.secure, "/etc/fdp/pki");
    const auto flag = std::find(in.args.begin(), in.args.end(), "--secure");
    ASSERT_NE(flag, in.args.end()) << name;
    EXPECT_EQ(*(flag + 1), "/etc/fdp/pki");
  }
  // Mixing vendors under DDS-Security is refused by name (the vendors' handshakes do not meet).
  const std::string mixed = error_of(R"(
dds { vendor: "cyclonedds" secure: "/etc/fdp/pki" }
process { name: "a" role: ROUTER binary: "/bin/sh" }
process { name: "b" role: ACTOR binary: "/bin/sh" dds { vendor: "fastdds" } }
)");
  EXPECT_NE(mixed.find("a secure graph must use one DDS vendor: a.0 uses cyclonedds, b.0 uses "
                       "fastdds"),
            std::string::npos)
      << mixed;
  // The same graph without security is fine.
  EXPECT_EQ(error_of(R"(
dds { vendor: "cyclonedds" }
process { name: "a" role: ROUTER binary: "/bin/sh" }
process { name: "b" role: ACTOR binary: "/bin/sh" dds { vendor: "fastdds" } }
)"),
            "");
}

TEST(launch_graph_file, SubstitutesParametersAndIndex) {
  const auto g = fl::GraphFile::parse(R"(
parameter { name: "ckpt" value: "a.pb" }
dds { vendor: "cyclonedds" domain: 9 topic_prefix: "t_" }
env { name: "GRAPH" value: "${ckpt}" }
process { name: "w" role: ACTOR count: 2 arg: "--checkpoint" arg: "${ckpt}" arg: "c${index}of${count}$$"
          env { name: "WHO" value: "${process}.${index}" } dds { domain: 10 } }
)",
                                      "g.pbtxt", {{"ckpt", "b.pb"}});
  const auto& in = g.find("w")->instances[1];
  EXPECT_EQ(in.binary, "fdp_actor");
  EXPECT_EQ(in.args,
            (std::vector<std::string>{"--checkpoint", "b.pb", "c1of2$", "--dds", "cyclonedds",
                                      "--domain", "10", "--topic-prefix", "t_"}));
  ASSERT_EQ(in.env.size(), 2u);
  EXPECT_EQ(in.env[0], (std::pair<std::string, std::string>{"GRAPH", "b.pb"}));
  EXPECT_EQ(in.env[1], (std::pair<std::string, std::string>{"WHO", "w.1"}));
}

TEST(launch_graph_file, UnknownFieldNamesLine) {
  const std::string e = error_of("name: \"g\"\nprocess {\n  name: \"a\"\n  cont: 3\n}\n");
  EXPECT_NE(e.find("g.pbtxt:4:"), std::string::npos) << e;
  EXPECT_NE(e.find("cont"), std::string::npos) << e;
}

TEST(launch_graph_file, BadCountNamesLineAndValue) {
  const std::string e = error_of("process {\n  name: \"a\"\n  role: ROUTER\n  count: 0\n}\n");
  EXPECT_NE(e.find("g.pbtxt:4:"), std::string::npos) << e;
  EXPECT_NE(e.find("count must be >= 1, got 0"), std::string::npos) << e;
  const std::string p = error_of(
      "parameter { name: \"K\" value: \"four\" }\nprocess { name: \"a\" role: ACTOR count_param: "
      "\"K\" }\n");
  EXPECT_NE(p.find("g.pbtxt:2:"), std::string::npos) << p;
  EXPECT_NE(p.find("'four'"), std::string::npos) << p;
}

TEST(launch_graph_file, ACountBeyondTheBoundIsRefusedBeforeExpanding) {
  // Found by fuzzing (tests/fuzz/corpus/graph_file/timeout-*): a count_param of 538721567 was
  // expanded instance by instance.
  const std::string e = error_of(R"(parameter { name: "K" value: "538721567" }
process { name: "a" role: ACTOR count_param: "K" })");
  EXPECT_NE(e.find("count 538721567 is more than the 1024 instances"), std::string::npos) << e;
  EXPECT_NE(e.find("g.pbtxt:2"), std::string::npos) << e;
  EXPECT_NE(error_of(proc("b", "count: 1025")).find("count 1025"), std::string::npos);
  EXPECT_EQ(error_of(proc("c", "count: 1024")), "");
}

TEST(launch_graph_file, UnknownParameterNamesLineAndValue) {
  const std::string e = error_of("parameter { name: \"ckpt\" value: \"x\" }\n" + proc("a") +
                                 "process {\n name: \"b\"\n role: ACTOR\n arg: \"--checkpoint\"\n "
                                 "arg: \"${chekpoint}\"\n}\n");
  EXPECT_NE(e.find("g.pbtxt:7:"), std::string::npos) << e;
  EXPECT_NE(e.find("${chekpoint}"), std::string::npos) << e;
  EXPECT_NE(e.find("ckpt"), std::string::npos) << e;  // lists the known ones
  EXPECT_NE(error_of(proc("a", R"(arg: "$HOME")")).find("'$HOME'"), std::string::npos);
  EXPECT_NE(error_of(proc("a", R"(arg: "${x")")).find("unterminated"), std::string::npos);
}

TEST(launch_graph_file, GatingCycleIsNamed) {
  const std::string e = error_of(proc("a", R"(start_after { ready: "b" })") +
                                 proc("b", R"(start_after { exited: "c" })") +
                                 proc("c", R"(start_after { ready: "a" })"));
  EXPECT_NE(e.find("cycle"), std::string::npos) << e;
  EXPECT_NE(e.find("a -> b -> c -> a"), std::string::npos) << e;
  EXPECT_NE(error_of(proc("a", R"(start_after { ready: "a" })")).find("itself"), std::string::npos);
}

TEST(launch_graph_file, OtherBadValues) {
  struct Case {
    std::string text, expect;
  };
  const std::vector<Case> cases = {
      {proc("a") + proc("a"), "used twice"},
      {proc("a", R"(start_after { ready: "nobody" })"), "unknown process 'nobody'"},
      {proc("a", "restart { initial_backoff_s: -1 }"), "initial_backoff_s must be >= 0"},
      {proc("a", "restart { multiplier: 0.5 }"), "multiplier must be >= 1, got 0.5"},
      {proc("a", "restart { max_restarts: -2 }"), "max_restarts must be >= 0"},
      {proc("a", R"(dds { vendor: "opendds" })"), "got 'opendds'"},
      {proc("a", "dds { domain: 300 }"), "0..232, got 300"},
      {proc("a", R"(dds { profile: "wan" })"), "got 'wan'"},
      {proc("a", R"(env { name: "A=B" })"), "'A=B'"},
      {proc("a b"), "'a b'"},
      {R"(process { name: "a" })", "role is required"},
      {R"(process { name: "a" role: OTHER })", "needs a binary"},
      {proc("a") + R"(exit_with: "b")", "exit_with names unknown process 'b'"},
      {"parameter { name: \"index\" value: \"1\" }\n" + proc("a"), "built in"},
      {"parameter { name: \"p\" }\n" + proc("a"), "--set p=VALUE"},
      {"", "no process"},
  };
  for (const auto& c : cases) {
    const std::string e = error_of(c.text);
    EXPECT_NE(e.find(c.expect), std::string::npos) << c.text << "\n  gave: " << e;
    EXPECT_EQ(e.rfind("g.pbtxt", 0), 0u) << e;
  }
  EXPECT_NE(error_of(proc("a"), {{"nope", "1"}}).find("--set nope=1"), std::string::npos);
}

TEST(launch_graph_file, ReadyGateAcrossHostsIsRefused) {
  const auto g = fl::GraphFile::parse(
      proc("a", R"(host: "h1")") + proc("b", R"(host: "h2" start_after { ready: "a" })"),
      "g.pbtxt");
  EXPECT_NO_THROW(g.check_for_host("h1"));  // b is not started there
  try {
    g.check_for_host("h2");
    FAIL() << "no error";
  } catch (const fdp::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("host 'h1'"), std::string::npos) << e.what();
  }
}

TEST(launch_graph_file, BackoffGrowsAndCaps) {
  fl::Restart r;
  r.initial_backoff = std::chrono::milliseconds(100);
  r.max_backoff = std::chrono::milliseconds(500);
  r.multiplier = 2;
  EXPECT_EQ(r.backoff(1).count(), 100);
  EXPECT_EQ(r.backoff(2).count(), 200);
  EXPECT_EQ(r.backoff(3).count(), 400);
  EXPECT_EQ(r.backoff(4).count(), 500);
  EXPECT_EQ(r.backoff(40).count(), 500);
}

TEST(launch_graph_file, DryRunCommandLineIsQuoted) {
  const auto g = fl::GraphFile::parse(
      proc("a", R"(arg: "-c" arg: "echo 'hi' there" env { name: "X" value: "1 2" })"), "g.pbtxt");
  fl::LaunchOptions o;
  o.host = "any";
  const auto p = fl::plan(g, o, true);
  ASSERT_EQ(p.size(), 1u);
  EXPECT_EQ(p[0].text(), "X='1 2' /bin/sh -c 'echo '\\''hi'\\'' there'");
}
