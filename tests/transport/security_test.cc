// DDS-Security over real participants and processes (deploy/security/make_pki.sh PKIs): roles
// that may talk do, on each vendor; a participant without an identity hears nothing; a
// role may not publish what its grant leaves out; missing or foreign files refuse to start.
// Domains used here: 174, 175, 178, 179.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <set>

#include "tests/transport/child_process.h"
#include "tests/transport/pki.h"
#include "tests/transport/samples.h"
#include "transport/participant.h"
#include "transport/security.h"

#ifndef FDP_TRANSPORT_PROBE
#error "FDP_TRANSPORT_PROBE must name the probe executable"
#endif

namespace fdp::testing {
namespace {

using namespace std::chrono_literals;
using tp::Vendor;
namespace fs = std::filesystem;

// One PKI per test process, made by the script users run.
class Pki {
 public:
  static const std::string& dir() {
    static Pki pki("graph");
    return pki.dir_;
  }
  // A second, unrelated CA: its identities are not the graph's.
  static const std::string& foreign_dir() {
    static Pki pki("foreign");
    return pki.dir_;
  }

 private:
  explicit Pki(const std::string& what) {
    dir_ = fs::temp_directory_path() / fmt::format("fdp_pki_{}_{}", getpid(), what);
    fs::remove_all(dir_);
    if (!make_pki(dir_)) ADD_FAILURE() << "make_pki.sh failed for " << dir_;
  }
  ~Pki() { fs::remove_all(dir_); }
  std::string dir_;
};

tp::ParticipantOptions options(const std::string& prefix, const std::string& dir,
                               const std::string& role) {
  tp::ParticipantOptions o;
  o.name = "security-test-" + (role.empty() ? std::string("plain") : role);
  o.topic_prefix = prefix;
  o.security_dir = dir;
  o.security_role = role;
  return o;
}

std::string prefix(const std::string& what) { return fmt::format("s{}_{}_", getpid(), what); }

// The probe answering score requests with component index `id`, secure as the actor role when
// `dir` is given, plain otherwise.
std::unique_ptr<ChildProcess> start_actor(Vendor vendor, int domain, const std::string& prefix,
                                          int id, const std::string& dir) {
  std::vector<std::string> argv = {FDP_TRANSPORT_PROBE,
                                   "--dds",
                                   tp::to_string(vendor),
                                   "--domain",
                                   std::to_string(domain),
                                   "--prefix",
                                   prefix,
                                   "--echo-id",
                                   std::to_string(id)};
  if (!dir.empty()) argv.insert(argv.end(), {"--secure", dir, "--role", "actor"});
  auto child = std::make_unique<ChildProcess>(argv);
  if (!child->expect_line("READY", 15s)) {
    ADD_FAILURE() << "probe " << tp::to_string(vendor) << " did not get ready";
    return nullptr;
  }
  return child;
}

// Sends score requests for `wait` (or until component `until` answers); the components that
// answered.
std::set<uint32_t> ask(tp::Participant& p, std::chrono::milliseconds wait, int until = -1) {
  auto w = p.create_writer<tp::ScoreRequest>();
  auto r = p.create_reader<tp::ScoreReply>({});
  const auto deadline = std::chrono::steady_clock::now() + wait;
  const tp::ScoreRequest req = make_score_request();
  std::set<uint32_t> answered;
  while (std::chrono::steady_clock::now() < deadline) {
    w.write(req);
    if (auto got = r.take_wait(300ms)) {
      EXPECT_EQ(got->data.eps, req.noisy_actions);
      answered.insert(got->data.component_index);
      if (until >= 0 && answered.count(static_cast<uint32_t>(until))) break;
    }
  }
  return answered;
}

struct Pair {
  Vendor local;
  Vendor peer;
  int index;
};

std::string pair_name(const ::testing::TestParamInfo<Pair>& info) {
  auto v = [](Vendor x) { return x == Vendor::kFastDds ? std::string("fast") : "cyclone"; };
  return v(info.param.local) + "_" + v(info.param.peer);
}

class secure_pairs : public ::testing::TestWithParam<Pair> {};

TEST_P(secure_pairs, only_identities_of_the_graph_talk) {
  const Pair pr = GetParam();
  const int domain = 174 + pr.index;
  const std::string pre = prefix("talk");
  auto secure_actor = start_actor(pr.peer, domain, pre, 3, Pki::dir());
  auto plain_actor = start_actor(pr.peer, domain, pre, 4, "");
  ASSERT_TRUE(secure_actor && plain_actor);
  {
    // The router identity is answered by the secure actor, never by the plain one.
    auto router = tp::make_participant(pr.local, domain, options(pre, Pki::dir(), "router"));
    ASSERT_TRUE(ask(*router, 20s, 3).count(3)) << "no reply from the secure actor";
    EXPECT_EQ(ask(*router, 2s), std::set<uint32_t>{3}) << "a plain actor answered a secure router";
    if (pr.local == Vendor::kCycloneDds) {
      // Cyclone: one identity per domain and process; a plain participant is refused by name.
      try {
        tp::make_participant(pr.local, domain, options(pre, "", ""));
        ADD_FAILURE() << "a plain participant joined a secure Cyclone domain";
      } catch (const fdp::InputError& e) {
        EXPECT_NE(std::string(e.what()).find("one identity per domain and process"),
                  std::string::npos)
            << e.what();
      }
    }
  }
  // A participant without an identity hears the plain actor only: the secure one is not matched.
  if (pr.local == Vendor::kFastDds) {
    auto plain = tp::make_participant(pr.local, domain, options(pre, "", ""));
    EXPECT_EQ(ask(*plain, 20s, 4), std::set<uint32_t>{4});
    EXPECT_EQ(ask(*plain, 2s), std::set<uint32_t>{4}) << "the secure actor answered a plain client";
  }
  for (auto* probe : {secure_actor.get(), plain_actor.get()}) {
    probe->write_line("exit");
    auto status = probe->wait(10s);
    ASSERT_TRUE(status);
    EXPECT_TRUE(WIFEXITED(*status) && WEXITSTATUS(*status) == 0);
  }
}

// One vendor per secure graph: Fast DDS 2.9 as handshake initiator sends its key agreement in an
// encoding Cyclone DDS 0.10 cannot read (eProsima/Fast-DDS#3802; which side initiates depends on
// the participants' GUIDs), so mixed pairs match only sometimes. The launcher refuses a mixed
// secure graph (launch_graph_file.SecureModeReachesEveryProcessOnOneVendor).
const Pair kPairs[] = {{Vendor::kFastDds, Vendor::kFastDds, 0},
                       {Vendor::kCycloneDds, Vendor::kCycloneDds, 1}};
INSTANTIATE_TEST_SUITE_P(pairs, secure_pairs, ::testing::ValuesIn(kPairs), pair_name);

class secure_vendor : public ::testing::TestWithParam<Vendor> {};

TEST_P(secure_vendor, a_role_may_publish_only_what_its_grant_names) {
  const Vendor v = GetParam();
  const int domain = 178 + (v == Vendor::kFastDds ? 0 : 1);
  const std::string pre = prefix("grant");
  {
    auto actor = tp::make_participant(v, domain, options(pre, Pki::dir(), "actor"));
    try {
      actor->create_writer<tp::ParameterChunk>();
      ADD_FAILURE() << "an actor was allowed to publish parameter chunks";
    } catch (const tp::TransportError& e) {
      EXPECT_NE(std::string(e.what()).find("fdp_parameter_chunk"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("secure as 'actor'"), std::string::npos) << e.what();
    }
    EXPECT_THROW(actor->create_writer<tp::ControlCommand>(), tp::TransportError);
    // What the grant names is allowed.
    EXPECT_NO_THROW(actor->create_writer<tp::ScoreReply>());
    EXPECT_NO_THROW(actor->create_reader<tp::ScoreRequest>({}));
  }
  // One identity at a time (Cyclone takes one per domain and process).
  auto learner = tp::make_participant(v, domain, options(pre, Pki::dir(), "learner"));
  EXPECT_NO_THROW(learner->create_writer<tp::ParameterChunk>());
  EXPECT_THROW(learner->create_reader<tp::ScoreRequest>({}), tp::TransportError);
  EXPECT_THROW(learner->create_writer<tp::ScoreReply>(), tp::TransportError);
}

TEST_P(secure_vendor, missing_or_foreign_files_refuse_to_start) {
  const Vendor v = GetParam();
  const int domain = 178 + (v == Vendor::kFastDds ? 0 : 1);
  const std::string pre = prefix("refuse");
  const std::string empty = fs::temp_directory_path() / fmt::format("fdp_pki_{}_empty", getpid());
  fs::create_directories(empty);
  try {
    tp::make_participant(v, domain, options(pre, empty, "router"));
    ADD_FAILURE() << "a participant started without its files";
  } catch (const fdp::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("ca.pem is missing"), std::string::npos) << e.what();
  }
  EXPECT_THROW(tp::make_participant(v, domain, options(pre, Pki::dir(), "admin")), fdp::InputError);
  // The router's identity from another CA, beside the graph's CA and documents: refused by the
  // vendor's authentication plugin at creation.
  const std::string mixed = fs::temp_directory_path() / fmt::format("fdp_pki_{}_mixed", getpid());
  fs::create_directories(mixed);
  for (const char* f : {"ca.pem", "governance.p7s", "permissions.p7s"}) {
    fs::copy_file(fs::path(Pki::dir()) / f, fs::path(mixed) / f,
                  fs::copy_options::overwrite_existing);
  }
  for (const char* f : {"router.pem", "router.key"}) {
    fs::copy_file(fs::path(Pki::foreign_dir()) / f, fs::path(mixed) / f,
                  fs::copy_options::overwrite_existing);
  }
  EXPECT_THROW(tp::make_participant(v, domain, options(pre, mixed, "router")), tp::TransportError);
  fs::remove_all(empty);
  fs::remove_all(mixed);
}

INSTANTIATE_TEST_SUITE_P(vendors, secure_vendor,
                         ::testing::Values(Vendor::kFastDds, Vendor::kCycloneDds),
                         [](const ::testing::TestParamInfo<Vendor>& i) {
                           return i.param == Vendor::kFastDds ? std::string("fast") : "cyclone";
                         });

}  // namespace
}  // namespace fdp::testing
