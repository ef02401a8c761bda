// Transport pieces that need no network: vendor selection, QoS table, profile loading, errors.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <thread>

#include <dds/dds.h>
#include <spdlog/sinks/ringbuffer_sink.h>

#include <fastdds/dds/log/Log.hpp>

#include "common/log.h"
#include "transport/cli.h"
#include "transport/detail/backends.h"
#include "transport/fastdds_shm.h"
#include "transport/participant.h"

namespace fdp::transport {
namespace {

TEST(transport_unit, parse_vendor) {
  EXPECT_EQ(parse_vendor("fastdds"), Vendor::kFastDds);
  EXPECT_EQ(parse_vendor("cyclonedds"), Vendor::kCycloneDds);
  EXPECT_EQ(parse_vendor("cyclone"), Vendor::kCycloneDds);
  EXPECT_THROW(parse_vendor("opendds"), fdp::InputError);
  try {
    parse_vendor("rti", "FDP_DDS");
    FAIL();
  } catch (const fdp::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("FDP_DDS"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("rti"), std::string::npos);
  }
}

TEST(transport_unit, vendor_from_flag_then_env_then_fastdds) {
  unsetenv("FDP_DDS");
  EXPECT_EQ(default_vendor(), Vendor::kFastDds);
  setenv("FDP_DDS", "cyclonedds", 1);
  EXPECT_EQ(default_vendor(), Vendor::kCycloneDds);
  char a0[] = "x", a1[] = "--dds", a2[] = "fastdds", a3[] = "--dds=fastdds";
  char* argv1[] = {a0, a1, a2, nullptr};
  EXPECT_EQ(vendor_from_args(3, argv1), Vendor::kFastDds);
  char* argv2[] = {a0, a3, nullptr};
  EXPECT_EQ(vendor_from_args(2, argv2), Vendor::kFastDds);
  char* argv3[] = {a0, nullptr};
  EXPECT_EQ(vendor_from_args(1, argv3), Vendor::kCycloneDds);
  EXPECT_EQ(resolve_vendor(std::nullopt), Vendor::kCycloneDds);
  EXPECT_EQ(resolve_vendor(std::string("fastdds")), Vendor::kFastDds);
  setenv("FDP_DDS", "bogus", 1);
  EXPECT_THROW(default_vendor(), fdp::InputError);
  unsetenv("FDP_DDS");
}

TEST(transport_unit, qos_table) {
  auto ann = qos_for(TopicKind::kAnnouncement);
  EXPECT_EQ(ann.durability, Durability::kTransientLocal);
  EXPECT_EQ(ann.depth, 1);
  EXPECT_EQ(ann.max_instances, static_cast<int>(kMaxComponents));  // the receivers' own bound
  for (auto k : {TopicKind::kRequest, TopicKind::kReply, TopicKind::kControl, TopicKind::kEvent,
                 TopicKind::kStatistics, TopicKind::kParameters}) {
    auto q = qos_for(k);
    EXPECT_EQ(q.durability, Durability::kVolatile) << to_string(k);
    EXPECT_EQ(q.reliability, Reliability::kReliable) << to_string(k);
    EXPECT_EQ(q.liveliness_lease, std::chrono::milliseconds(1000)) << to_string(k);
    EXPECT_GT(q.depth, 1) << to_string(k);
  }
  EXPECT_TRUE(MessageTraits<ComponentAnnouncement>::kKeyed);
  EXPECT_FALSE(MessageTraits<ScoreRequest>::kKeyed);
  EXPECT_STREQ(type_name(MessageType::kScoreReply), "fdp::msg::ScoreReply");
}

// What receivers keep of peers' ids and statistics (transport/messages.h), at and past the
// bounds, with the offending field named.
TEST(transport_unit, peer_strings_and_statistics_are_bounded) {
  EXPECT_EQ(id_problem("router_id", std::string(kMaxIdBytes, 'a')), "");
  EXPECT_EQ(id_problem("router_id", std::string(kMaxIdBytes + 1, 'a')),
            "router_id has 257 bytes, at most 256");
  EXPECT_EQ(bounded_error("short"), "short");
  const auto cut = bounded_error(std::string(kMaxErrorBytes + 10, 'e'));
  EXPECT_EQ(cut.substr(kMaxErrorBytes), "... (4106 bytes)");

  Statistics s;
  s.source_id = "router-1";
  s.names = {"requests", "ok"};
  s.values = {1, 2};
  EXPECT_EQ(statistics_problem(s), "");
  s.values.pop_back();
  EXPECT_EQ(statistics_problem(s), "2 names and 1 values (aligned, at most 256)");
  s.values = {1, 2};
  s.names[1] = std::string(kMaxIdBytes + 1, 'n');
  EXPECT_EQ(statistics_problem(s), "a statistic's name has 257 bytes, at most 256");
  s.names.assign(kMaxStatisticsValues + 1, "x");
  s.values.assign(kMaxStatisticsValues + 1, 0);
  EXPECT_NE(statistics_problem(s), "");
  s = {};
  s.source_id = std::string(kMaxIdBytes + 1, 's');
  EXPECT_EQ(statistics_problem(s), "source_id has 257 bytes, at most 256");
}

TEST(transport_unit, loopback_profiles_say_what_design_says) {
  ParticipantOptions o;
  const std::string cyc = detail::load_profile(Vendor::kCycloneDds, o, "x");
  EXPECT_NE(cyc.find("<NetworkInterface name=\"lo\"/>"), std::string::npos);
  EXPECT_NE(cyc.find("<AllowMulticast>false</AllowMulticast>"), std::string::npos);
  EXPECT_NE(cyc.find("<ParticipantIndex>auto</ParticipantIndex>"), std::string::npos);
  EXPECT_NE(cyc.find("<Peer address=\"127.0.0.1\"/>"), std::string::npos);
  EXPECT_NE(cyc.find("<GenerateKeyhash>true</GenerateKeyhash>"), std::string::npos);
  const std::string fast = detail::load_profile(Vendor::kFastDds, o, "fdp_test_profile");
  EXPECT_NE(fast.find("profile_name=\"fdp_test_profile\""), std::string::npos);
  EXPECT_NE(fast.find("<useBuiltinTransports>false</useBuiltinTransports>"), std::string::npos);
  EXPECT_NE(fast.find("<type>UDPv4</type>"), std::string::npos);
  EXPECT_NE(fast.find("<address>127.0.0.1</address>"), std::string::npos);
  EXPECT_EQ(fast.find("@FDP"), std::string::npos);
}

TEST(transport_unit, multi_interface_profiles_substitute_lists) {
  ParticipantOptions o;
  o.profile = Profile::kMultiInterface;
  o.interfaces = {"10.1.0.5", "eth1"};
  o.peers = {"10.1.0.6"};
  const std::string cyc = detail::load_profile(Vendor::kCycloneDds, o, "x");
  EXPECT_NE(cyc.find("<NetworkInterface address=\"10.1.0.5\"/>"), std::string::npos);
  EXPECT_NE(cyc.find("<NetworkInterface name=\"eth1\"/>"), std::string::npos);
  EXPECT_NE(cyc.find("<Peer address=\"10.1.0.6\"/>"), std::string::npos);
  EXPECT_EQ(cyc.find("@FDP"), std::string::npos);
  // Fast DDS whitelists take addresses only.
  EXPECT_THROW(detail::load_profile(Vendor::kFastDds, o, "y"), fdp::InputError);
  o.interfaces = {"10.1.0.5"};
  const std::string fast = detail::load_profile(Vendor::kFastDds, o, "y");
  EXPECT_NE(fast.find("<interfaceWhiteList><address>10.1.0.5</address></interfaceWhiteList>"),
            std::string::npos);
  EXPECT_NE(fast.find("<address>10.1.0.6</address>"), std::string::npos);
  EXPECT_EQ(fast.find("@FDP"), std::string::npos);
  o.peers = {"not-an-ip"};
  EXPECT_THROW(detail::load_profile(Vendor::kCycloneDds, o, "z"), fdp::InputError);
}

// A peer can make a vendor warn at will (a malformed packet, a refused sample: one line each).
// Each vendor's own log reaches the "transport" logger through log::Limit: a flood of 1000
// warnings writes at most 20 lines a second, and the next line says how many were left out.
// Before, each was written. Both vendors' real log paths (routed as a participant routes them).
TEST(transport_unit, a_vendor_warning_flood_is_rate_limited) {
  auto sink = std::make_shared<spdlog::sinks::ringbuffer_sink_mt>(4096);
  auto log = fdp::log::get("transport");
  log->sinks().push_back(sink);
  ParticipantOptions loopback;
  detail::validate_fastdds_profile(loopback);          // routes Fast DDS's log
  detail::validate_cyclonedds_profile(loopback, 231);  // and Cyclone's
  const auto count = [&](const std::string& marker) {
    int n = 0;
    for (const auto& line : sink->last_formatted()) n += line.find(marker) != std::string::npos;
    return n;
  };
  for (int i = 0; i < 1000; ++i) EPROSIMA_LOG_WARNING(TEST, "fdp-flood-fast " << i);
  eprosima::fastdds::dds::Log::Flush();
  for (int i = 0; i < 1000; ++i)
    dds_log(DDS_LC_WARNING, __FILE__, __LINE__, __func__, "fdp-flood-cyclone %d\n", i);
  const int fast = count("fdp-flood-fast"), cyclone = count("fdp-flood-cyclone");
  EXPECT_GE(fast, 1);
  EXPECT_LE(fast, 40);  // 20 a second; the flood may straddle a second's edge
  EXPECT_GE(cyclone, 1);
  EXPECT_LE(cyclone, 40);
  // A second on, the next line of each says how many were left out.
  std::this_thread::sleep_for(std::chrono::milliseconds(1100));
  EPROSIMA_LOG_WARNING(TEST, "fdp-flood-fast last");
  eprosima::fastdds::dds::Log::Flush();
  dds_log(DDS_LC_WARNING, __FILE__, __LINE__, __func__, "fdp-flood-cyclone last\n");
  EXPECT_EQ(
      count(fmt::format("fdp-flood-fast last ({} earlier fastdds lines left out)", 1000 - fast)),
      1);
  EXPECT_EQ(count(fmt::format("fdp-flood-cyclone last ({} earlier cyclonedds lines left out)",
                              1000 - cyclone)),
            1);
  log->sinks().pop_back();
}

// The middleware itself accepts every shipped profile (a typo in a file that tests never use for
// traffic would otherwise go unnoticed). Restricted to 127.0.0.1 / lo: no traffic leaves the host.
TEST(transport_unit, middleware_accepts_every_profile) {
  ParticipantOptions loopback;
  EXPECT_NO_THROW(detail::validate_fastdds_profile(loopback));
  EXPECT_NO_THROW(detail::validate_cyclonedds_profile(loopback, 231));
  ParticipantOptions multi;
  multi.profile = Profile::kMultiInterface;
  multi.interfaces = {"127.0.0.1"};
  multi.peers = {"127.0.0.1"};
  EXPECT_NO_THROW(detail::validate_fastdds_profile(multi));
  EXPECT_NO_THROW(detail::validate_cyclonedds_profile(multi, 231));
  // And refuses a broken one, naming the problem.
  const std::string dir = fmt::format("/tmp/fdp_bad_profiles_{}", getpid());
  std::filesystem::create_directories(dir);
  std::ofstream(dir + "/cyclonedds_loopback.xml")
      << "<CycloneDDS><Domain><Bogus/></Domain></CycloneDDS>";
  std::ofstream(dir + "/fastdds_loopback.xml") << "<dds><profiles><participant>";
  ParticipantOptions bad;
  bad.profile_dir = dir;
  EXPECT_THROW(detail::validate_cyclonedds_profile(bad, 231), TransportError);
  EXPECT_THROW(detail::validate_fastdds_profile(bad), TransportError);
  std::filesystem::remove_all(dir);
}

TEST(transport_unit, bad_arguments_are_input_errors) {
  EXPECT_THROW(make_participant(Vendor::kFastDds, 233), fdp::InputError);
  EXPECT_THROW(make_participant(Vendor::kCycloneDds, -1), fdp::InputError);
  ParticipantOptions o;
  o.profile_dir = "/nonexistent/dds";
  try {
    make_participant(Vendor::kCycloneDds, 5, o);
    FAIL();
  } catch (const fdp::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dds/cyclonedds_loopback.xml"),
              std::string::npos);
  }
}

TEST(transport_unit, middleware_errors_name_the_operation) {
  try {
    throw_middleware_error("cyclonedds", "dds_create_topic", "domain 3 topic 'x'", -3,
                           "Bad parameter");
    FAIL();
  } catch (const TransportError& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("cyclonedds dds_create_topic failed"), std::string::npos);
    EXPECT_NE(w.find("topic 'x'"), std::string::npos);
  }
}

TEST(transport_unit, cli_flags) {
  unsetenv("FDP_DDS");
  unsetenv("FDP_DDS_DOMAIN");
  {
    CLI::App app{"t"};
    TransportFlags f;
    add_transport_flags(app, f);
    const char* argv[] = {"t",   "--dds",       "cyclonedds", "--domain", "17", "--topic-prefix",
                          "g1_", "--partition", "lab"};
    app.parse(9, argv);
    EXPECT_EQ(f.vendor(), Vendor::kCycloneDds);
    EXPECT_EQ(f.domain_id(), 17);
    auto o = f.options("actor", "actor-1");
    EXPECT_EQ(o.name, "actor-1");
    EXPECT_EQ(o.topic_prefix, "g1_");
    EXPECT_EQ(o.partition, "lab");
    EXPECT_EQ(o.profile, Profile::kLoopback);
  }
  {
    CLI::App app{"t"};
    TransportFlags f;
    add_transport_flags(app, f);
    const char* argv[] = {"t"};
    app.parse(1, argv);
    setenv("FDP_DDS_DOMAIN", "9", 1);
    EXPECT_EQ(f.domain_id(), 9);
    EXPECT_EQ(f.vendor(), Vendor::kFastDds);
    unsetenv("FDP_DDS_DOMAIN");
    EXPECT_EQ(f.domain_id(), 0);
  }
  {
    CLI::App app{"t"};
    TransportFlags f;
    add_transport_flags(app, f);
    const char* bad_vendor[] = {"t", "--dds", "rti"};
    EXPECT_THROW(app.parse(3, bad_vendor), CLI::ValidationError);
  }
  {
    CLI::App app{"t"};
    TransportFlags f;
    add_transport_flags(app, f);
    const char* bad_domain[] = {"t", "--domain", "300"};
    EXPECT_THROW(app.parse(3, bad_domain), CLI::ValidationError);
  }
  {
    CLI::App app{"t"};
    TransportFlags f;
    add_transport_flags(app, f);
    const char* argv[] = {"t", "--dds", "fastdds", "--dds-shm"};
    app.parse(4, argv);
    EXPECT_TRUE(f.options("actor", "a").fastdds_shared_memory);
  }
  {
    // Cyclone has no shared-memory transport here: refused by name, not ignored.
    CLI::App app{"t"};
    TransportFlags f;
    add_transport_flags(app, f);
    const char* argv[] = {"t", "--dds", "cyclonedds", "--dds-shm"};
    app.parse(4, argv);
    try {
      f.options("actor", "a");
      ADD_FAILURE() << "--dds-shm on Cyclone DDS was accepted";
    } catch (const std::exception& e) {
      EXPECT_NE(std::string(e.what()).find("--dds-shm"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("cyclonedds"), std::string::npos) << e.what();
    }
  }
}

TEST(transport_unit, stale_fastdds_shared_memory_is_removed_live_is_kept) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / fmt::format("fdp_shm_test_{}", getpid());
  fs::create_directories(dir);
  auto touch = [&](const std::string& name) { std::ofstream(dir / name) << "x"; };
  // A dead process's segment and port (nobody holds their locks).
  touch("fastrtps_0123456789abcdef");
  touch("fastrtps_0123456789abcdef_el");
  touch("fastrtps_port7411");
  touch("fastrtps_port7411_el");
  touch("sem.fastrtps_port7411_mutex");
  // A live one: its lock is held.
  touch("fastrtps_fedcba9876543210");
  touch("fastrtps_fedcba9876543210_el");
  int fd = ::open((dir / "fastrtps_fedcba9876543210_el").c_str(), O_RDWR);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::flock(fd, LOCK_SH), 0);
  touch("unrelated_file");

  EXPECT_EQ(clean_fastdds_shared_memory(dir.string()), 5);
  EXPECT_FALSE(fs::exists(dir / "fastrtps_0123456789abcdef"));
  EXPECT_FALSE(fs::exists(dir / "fastrtps_port7411"));
  EXPECT_FALSE(fs::exists(dir / "sem.fastrtps_port7411_mutex"));
  EXPECT_TRUE(fs::exists(dir / "fastrtps_fedcba9876543210"));
  EXPECT_TRUE(fs::exists(dir / "fastrtps_fedcba9876543210_el"));
  EXPECT_TRUE(fs::exists(dir / "unrelated_file"));
  ::close(fd);
  EXPECT_EQ(clean_fastdds_shared_memory(dir.string()), 2);  // lock released: now stale
  fs::remove_all(dir);
}

}  // namespace
}  // namespace fdp::transport
