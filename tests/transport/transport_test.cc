// Transport tests over real DDS between real processes: this test process on one vendor, a
// fdp_transport_probe child on the other (all four pairs). Each test has its own domain id and
// topic prefix so that tests never hear each other. Domains used here: 150-153, 160-163,
// 170-173, 180-187, 154-159, 190-193, 198, 199, 200-203, 210-213, 220-223 (the unit tests use 231
// for a profile check without participants; bench/transport uses 120-134).
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <dirent.h>
#include <atomic>
#include <condition_variable>
#include <cstdio>
#include <memory>
#include <mutex>
#include <thread>

#include "tests/transport/child_process.h"
#include "tests/transport/samples.h"
#include "transport/participant.h"

#ifndef FDP_TRANSPORT_PROBE
#error "FDP_TRANSPORT_PROBE must name the probe executable"
#endif

namespace fdp::testing {
namespace {

using namespace std::chrono_literals;
using tp::Vendor;

struct Pair {
  Vendor local;
  Vendor peer;
  int index;
};

void PrintTo(const Pair& p, std::ostream* os) {
  *os << tp::to_string(p.local) << "<->" << tp::to_string(p.peer);
}

std::string pair_name(const ::testing::TestParamInfo<Pair>& info) {
  auto v = [](Vendor x) { return x == Vendor::kFastDds ? std::string("fast") : "cyclone"; };
  return v(info.param.local) + "_" + v(info.param.peer);
}

const Pair kPairs[] = {{Vendor::kFastDds, Vendor::kFastDds, 0},
                       {Vendor::kCycloneDds, Vendor::kCycloneDds, 1},
                       {Vendor::kFastDds, Vendor::kCycloneDds, 2},
                       {Vendor::kCycloneDds, Vendor::kFastDds, 3}};

// A peer's participant lease far longer than any wait of a test: what happens well within it was
// not caused by the lease running out.
constexpr std::chrono::milliseconds kLongLease{30000};

std::string unique_prefix(const std::string& what) {
  return fmt::format("t{}_{}_", getpid(), what);
}

std::unique_ptr<ChildProcess> start_probe(Vendor vendor, int domain, const std::string& prefix,
                                          std::vector<std::string> extra) {
  std::vector<std::string> argv = {
      FDP_TRANSPORT_PROBE, "--dds", tp::to_string(vendor), "--domain", std::to_string(domain),
      "--prefix",          prefix};
  argv.insert(argv.end(), extra.begin(), extra.end());
  auto child = std::make_unique<ChildProcess>(argv);
  if (!child->expect_line("READY", 10s)) {
    ADD_FAILURE() << "probe " << tp::to_string(vendor) << " did not get ready";
    return nullptr;
  }
  return child;
}

tp::ParticipantOptions local_options(const std::string& prefix) {
  tp::ParticipantOptions o;
  o.name = "transport-test";
  o.topic_prefix = prefix;
  return o;
}

// Writes `sample` on req_<topic> until the probe's echo arrives on rep_<topic> (a volatile
// reader may match a writer after its first sample), then compares every field.
template <typename T>
void expect_round_trip(tp::Participant& p, const T& sample) {
  const std::string base = tp::MessageTraits<T>::kDefaultTopic;
  SCOPED_TRACE(base);
  auto w = p.create_writer<T>("req_" + base);
  auto r = p.create_reader<T>({}, "rep_" + base);
  ASSERT_TRUE(w.wait_for_matched(1, 10s)) << "no reader matched req_" << base;
  ASSERT_TRUE(r.wait_for_matched(1, 10s)) << "no writer matched rep_" << base;
  std::optional<tp::Sample<T>> got;
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  while (!got && std::chrono::steady_clock::now() < deadline) {
    w.write(sample);
    got = r.take_wait(300ms);
  }
  ASSERT_TRUE(got) << "no echo on rep_" << base;
  EXPECT_TRUE(got->info.valid_data);
  EXPECT_EQ(got->info.instance_state, tp::InstanceState::kAlive);
  expect_eq(sample, got->data);
}

class transport_pairs : public ::testing::TestWithParam<Pair> {};

TEST_P(transport_pairs, round_trip_every_message) {
  const Pair pr = GetParam();
  const int domain = 150 + pr.index;
  const std::string prefix = unique_prefix("rt");
  auto probe = start_probe(pr.peer, domain, prefix, {"--mode", "echo"});
  ASSERT_TRUE(probe);
  auto p = tp::make_participant(pr.local, domain, local_options(prefix));
  EXPECT_EQ(p->vendor(), pr.local);
  EXPECT_EQ(p->domain(), domain);
  expect_round_trip(*p, make_action_request());
  expect_round_trip(*p, make_action_reply());
  expect_round_trip(*p, make_score_request());
  expect_round_trip(*p, make_score_reply());
  expect_round_trip(*p, make_announcement());
  expect_round_trip(*p, make_control());
  expect_round_trip(*p, make_episode_request());
  expect_round_trip(*p, make_episode());
  expect_round_trip(*p, make_statistics());
  expect_round_trip(*p, make_chunk());
  // Empty sequences and strings stay empty.
  expect_round_trip(*p, tp::ActionRequest{});
  probe->write_line("exit");
  auto status = probe->wait(5s);
  ASSERT_TRUE(status) << "probe did not exit";
  EXPECT_TRUE(WIFEXITED(*status) && WEXITSTATUS(*status) == 0);
}

TEST_P(transport_pairs, large_sample_crosses) {
  // A 192 KiB image: several UDP fragments.
  const Pair pr = GetParam();
  const int domain = 190 + pr.index;
  const std::string prefix = unique_prefix("large");
  auto probe = start_probe(pr.peer, domain, prefix, {"--mode", "echo"});
  ASSERT_TRUE(probe);
  auto p = tp::make_participant(pr.local, domain, local_options(prefix));
  expect_round_trip(*p, make_action_request(192 * 1024));
}

// Collects announcement samples from a reader callback.
struct AnnouncementLog {
  std::mutex mutex;
  std::vector<tp::Sample<tp::ComponentAnnouncement>> samples;
  void add(const tp::ComponentAnnouncement& a, const tp::SampleInfo& i) {
    std::lock_guard<std::mutex> lock(mutex);
    samples.push_back({a, i});
  }
  // Waits for a sample matching pred.
  template <typename Pred>
  bool wait_for(Pred pred, std::chrono::milliseconds timeout) {
    return tp::detail::poll_until(
        [&] {
          std::lock_guard<std::mutex> lock(mutex);
          for (const auto& s : samples) {
            if (pred(s)) return true;
          }
          return false;
        },
        timeout);
  }
  std::string dump() {
    std::lock_guard<std::mutex> lock(mutex);
    std::string out;
    for (const auto& s : samples) {
      out += fmt::format("[component {} version {} valid {} state {} publication {:x}] ",
                         s.data.component_index, s.data.parameter_version, s.info.valid_data,
                         static_cast<int>(s.info.instance_state), s.info.publication);
    }
    return out;
  }
  template <typename Pred>
  int count(Pred pred) {
    std::lock_guard<std::mutex> lock(mutex);
    int n = 0;
    for (const auto& s : samples) n += pred(s) ? 1 : 0;
    return n;
  }
};

TEST_P(transport_pairs, keyed_announcement_dispose_crosses) {
  // Writer: the probe (peer vendor); reader: this process (local vendor), joining late.
  const Pair pr = GetParam();
  const int domain = 160 + pr.index;
  const std::string prefix = unique_prefix("ann");
  auto probe = start_probe(pr.peer, domain, prefix,
                           {"--mode", "announce", "--component", "1", "--component", "2"});
  ASSERT_TRUE(probe);
  auto p = tp::make_participant(pr.local, domain, local_options(prefix));
  AnnouncementLog log;
  tp::ReaderCallbacks<tp::ComponentAnnouncement> cb;
  cb.on_data = [&](const auto& a, const auto& i) { log.add(a, i); };
  auto reader = p->create_reader<tp::ComponentAnnouncement>(cb);

  auto alive = [](uint32_t c) {
    return [c](const tp::Sample<tp::ComponentAnnouncement>& s) {
      return s.info.valid_data && s.data.component_index == c &&
             s.info.instance_state == tp::InstanceState::kAlive;
    };
  };
  // Transient-local: announcements written before this reader existed arrive.
  ASSERT_TRUE(log.wait_for(alive(1), 10s));
  ASSERT_TRUE(log.wait_for(alive(2), 10s));
  {
    std::lock_guard<std::mutex> lock(log.mutex);
    for (const auto& s : log.samples) {
      EXPECT_EQ(s.data.pid, static_cast<uint32_t>(probe->pid()));
      EXPECT_EQ(s.data.state, tp::ComponentState::kServing);
      EXPECT_EQ(s.data.architecture_hash, 0xabcdef0123456789ull + s.data.component_index);
    }
  }

  probe->write_line("dispose 1");
  ASSERT_TRUE(probe->expect_line("OK dispose 1", 5s));
  auto disposed = [](uint32_t c) {
    return [c](const tp::Sample<tp::ComponentAnnouncement>& s) {
      // Cyclone writers dispose with the whole sample (valid_data true), Fast DDS ones with
      // the key only (valid_data false): either way the state and key must be right.
      return s.info.instance_state == tp::InstanceState::kDisposed && s.data.component_index == c;
    };
  };
  EXPECT_TRUE(log.wait_for(disposed(1), 5s)) << "dispose of component 1 not seen: " << log.dump();
  // An update of component 2 afterwards is still alive and 2 was never disposed (a wrong key
  // hash would dispose the wrong instance).
  probe->write_line("announce 2 9");
  ASSERT_TRUE(probe->expect_line("OK announce 2 9", 5s));
  EXPECT_TRUE(log.wait_for(
      [](const auto& s) {
        return s.info.valid_data && s.data.component_index == 2 && s.data.parameter_version == 9;
      },
      5s));
  EXPECT_EQ(log.count(disposed(2)), 0) << log.dump();
  EXPECT_EQ(log.count(disposed(1)), 1) << log.dump();
  // Unregistering (the writer's autodispose is on) takes component 2 out of the alive set.
  probe->write_line("unregister 2");
  ASSERT_TRUE(probe->expect_line("OK unregister 2", 5s));
  EXPECT_TRUE(log.wait_for(
      [](const auto& s) {
        return s.data.component_index == 2 && s.info.instance_state != tp::InstanceState::kAlive;
      },
      5s))
      << "unregister of component 2 not seen: " << log.dump();
}

TEST_P(transport_pairs, clean_exit_takes_announcements_out) {
  // An actor that exits cleanly (participant deleted) must not stay announced. The probe's
  // participant lease is 30 s, so seeing the announcement go within 15 s shows that the clean
  // exit took it out, not the lease running out.
  const Pair pr = GetParam();
  const int domain = 220 + pr.index;
  const std::string prefix = unique_prefix("exitann");
  auto probe = start_probe(pr.peer, domain, prefix,
                           {"--mode", "announce", "--component", "4", "--participant-lease-ms",
                            std::to_string(kLongLease.count())});
  ASSERT_TRUE(probe);
  auto p = tp::make_participant(pr.local, domain, local_options(prefix));
  AnnouncementLog log;
  tp::ReaderCallbacks<tp::ComponentAnnouncement> cb;
  cb.on_data = [&](const auto& a, const auto& i) { log.add(a, i); };
  auto reader = p->create_reader<tp::ComponentAnnouncement>(cb);
  ASSERT_TRUE(log.wait_for([](const auto& s) { return s.info.valid_data; }, 10s));
  const auto t0 = std::chrono::steady_clock::now();
  probe->write_line("exit");
  ASSERT_TRUE(probe->wait(20s));
  EXPECT_TRUE(log.wait_for(
      [](const auto& s) {
        return s.data.component_index == 4 && s.info.instance_state != tp::InstanceState::kAlive;
      },
      kLongLease / 2))
      << "announcement still alive after a clean exit: " << log.dump();
  std::printf("%s -> %s: clean exit took the announcement out after %.3f s\n",
              tp::to_string(pr.peer), tp::to_string(pr.local),
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
}

int count_fastdds_shm_files() {
  int n = 0;
  if (DIR* d = opendir("/dev/shm")) {
    while (dirent* e = readdir(d))
      n += std::string(e->d_name).find("fastrtps") != std::string::npos;
    closedir(d);
  }
  return n;
}

TEST_P(transport_pairs, kill9_seen_through_liveliness) {
  const Pair pr = GetParam();
  const int domain = 170 + pr.index;
  const std::string prefix = unique_prefix("kill");
  const int shm_before = count_fastdds_shm_files();
  auto probe = start_probe(pr.peer, domain, prefix, {"--mode", "announce", "--component", "3"});
  ASSERT_TRUE(probe);
  auto p = tp::make_participant(pr.local, domain, local_options(prefix));
  AnnouncementLog log;
  std::atomic<int64_t> lost_at_ns{0};
  std::atomic<int> alive{0};
  std::atomic<uint64_t> lost_publication{0};
  // The order of the events: liveliness loss, then unmatched.
  std::atomic<int> events{0}, lost_order{0}, unmatched_order{0};
  tp::ReaderCallbacks<tp::ComponentAnnouncement> cb;
  cb.on_data = [&](const auto& a, const auto& i) { log.add(a, i); };
  cb.on_liveliness = [&](const tp::LivelinessEvent& e) {
    alive = e.alive_count;
    if (e.alive_count == 0 && e.not_alive_count_change > 0 && lost_at_ns == 0) {
      lost_publication = e.publication;
      lost_at_ns = std::chrono::steady_clock::now().time_since_epoch().count();
      lost_order = ++events;
    }
  };
  cb.on_matched = [&](const tp::MatchEvent& e) {
    if (e.current_count == 0 && unmatched_order == 0) unmatched_order = ++events;
  };
  auto reader = p->create_reader<tp::ComponentAnnouncement>(cb);
  ASSERT_TRUE(log.wait_for([](const auto& s) { return s.info.valid_data; }, 10s));
  ASSERT_TRUE(tp::detail::poll_until([&] { return alive.load() == 1; }, 5s))
      << "writer never reported alive";
  EXPECT_EQ(reader.liveliness().alive_count, 1);

  const auto killed = std::chrono::steady_clock::now();
  probe->kill(SIGKILL);
  ASSERT_TRUE(probe->wait(5s));
  // Liveliness lease 1 s: generous bounds of 10 leases on each wait; the protocol's claim is the
  // order (liveliness loss first, then the 2 s participant lease unmatches the writer).
  ASSERT_TRUE(tp::detail::poll_until([&] { return lost_at_ns.load() != 0; }, 10s))
      << "liveliness loss never reported (awaited 10 s)";
  const double seconds = (lost_at_ns.load() - killed.time_since_epoch().count()) / 1e9;
  RecordProperty("liveliness_lost_s", std::to_string(seconds));
  std::printf("%s -> %s: kill -9 seen through liveliness after %.3f s\n", tp::to_string(pr.peer),
              tp::to_string(pr.local), seconds);
  EXPECT_EQ(reader.liveliness().alive_count, 0);
  // The dead writer's instance is reported not alive right after the liveliness loss, once, on
  // every pair: NOT_ALIVE_NO_WRITERS synthesized by transport/ where the vendor reports nothing
  // (Cyclone<->Cyclone reports it disposed itself).
  EXPECT_TRUE(log.wait_for(
      [](const auto& s) {
        return s.data.component_index == 3 && !s.info.valid_data &&
               s.info.instance_state != tp::InstanceState::kAlive;
      },
      10s))
      << log.dump();
  EXPECT_EQ(
      log.count([](const auto& s) { return s.info.instance_state != tp::InstanceState::kAlive; }),
      1)
      << "reported more than once: " << log.dump();
  // The writer reported dead is the one that sent the announcement: how a router maps a
  // liveliness loss to the component that died.
  {
    std::lock_guard<std::mutex> lock(log.mutex);
    ASSERT_FALSE(log.samples.empty());
    EXPECT_EQ(log.samples.front().info.publication, lost_publication.load()) << log.dump();
  }
  // The dead participant's lease (2 s, ParticipantOptions::participant_lease) then unmatches it.
  EXPECT_TRUE(tp::detail::poll_until([&] { return reader.matched_count() == 0; }, 20s))
      << "dead writer still matched 20 s after kill -9";
  const double unmatched_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - killed).count();
  std::printf("%s -> %s: unmatched after %.3f s\n", tp::to_string(pr.peer), tp::to_string(pr.local),
              unmatched_s);
  ASSERT_TRUE(tp::detail::poll_until([&] { return unmatched_order.load() != 0; }, 20s))
      << "no unmatched callback (awaited 20 s)";
  EXPECT_LT(lost_order.load(), unmatched_order.load())
      << "the liveliness loss was reported only with the unmatching (participant lease)";
  // UDP-only profiles: a crashed Fast DDS process leaves nothing in /dev/shm.
  EXPECT_EQ(count_fastdds_shm_files(), shm_before);
}

// A peer that announces more invented component indices than a reader keeps instances (a writer
// of its own, not limited like ours) must not crowd out a real component announced after it:
// the reader keeps room for every index a graph can have. Before, the real announcement was
// lost on both vendors' readers.
TEST_P(transport_pairs, invented_announcement_keys_do_not_crowd_out_real_ones) {
  const Pair pr = GetParam();
  const int domain = 156 + pr.index;
  const std::string prefix = unique_prefix("flood");
  auto p = tp::make_participant(pr.local, domain, local_options(prefix));
  AnnouncementLog log;
  tp::ReaderCallbacks<tp::ComponentAnnouncement> cb;
  cb.on_data = [&](const auto& a, const auto& i) { log.add(a, i); };
  auto reader = p->create_reader<tp::ComponentAnnouncement>(cb);
  auto probe = start_probe(pr.peer, domain, prefix, {"--mode", "announce", "--component", "7"});
  ASSERT_TRUE(probe);
  ASSERT_TRUE(log.wait_for([](const auto& s) { return s.data.component_index == 7; }, 10s));
  // 2048 invented indices, then disposes and unregisters of them. Not a Fast DDS writer's
  // disposes into a Cyclone reader: they carry the key hash alone, and Cyclone DDS 0.10.2 gives
  // a dispose of an unknown key without data an instance without asking the topic's filter (it
  // filters only samples with data), so such a flood still fills it (docs/reliability.md).
  // fdp's Cyclone writers dispose with the whole sample.
  const bool disposes = !(pr.local == Vendor::kCycloneDds && pr.peer == Vendor::kFastDds);
  const std::string flood =
      fmt::format("flood 100000 {}{}", 2 * tp::kMaxComponents, disposes ? "" : " nodispose");
  probe->write_line(flood);
  ASSERT_TRUE(probe->expect_line("OK " + flood, 30s));
  // A real component announced afterwards arrives.
  probe->write_line("announce 3 5");
  ASSERT_TRUE(probe->expect_line("OK announce 3 5", 5s));
  EXPECT_TRUE(log.wait_for(
      [](const auto& s) {
        return s.info.valid_data && s.data.component_index == 3 && s.data.parameter_version == 5;
      },
      10s))
      << "the real announcement of component 3 did not arrive after "
      << log.count([](const auto&) { return true; }) << " samples";
  EXPECT_EQ(log.count([](const auto& s) { return s.data.component_index >= tp::kMaxComponents; }),
            0);
}

TEST_P(transport_pairs, other_domain_not_heard) {
  const Pair pr = GetParam();
  const int domain = 180 + 2 * pr.index;
  const std::string prefix = unique_prefix("dom");  // same prefix on both domains
  auto elsewhere = start_probe(pr.peer, domain + 1, prefix, {"--mode", "echo"});
  ASSERT_TRUE(elsewhere);
  auto p = tp::make_participant(pr.local, domain, local_options(prefix));
  auto w = p->create_writer<tp::ScoreRequest>("req_fdp_score_request");
  auto r = p->create_reader<tp::ScoreRequest>({}, "rep_fdp_score_request");
  const auto until = std::chrono::steady_clock::now() + 1500ms;
  while (std::chrono::steady_clock::now() < until) {
    w.write(make_score_request());
    EXPECT_FALSE(r.take_wait(100ms)) << "heard a probe on domain " << domain + 1;
  }
  EXPECT_EQ(w.matched_count(), 0);
  EXPECT_EQ(r.matched_count(), 0);
  // Positive control: the same probe on this domain is heard.
  auto here = start_probe(pr.peer, domain, prefix, {"--mode", "echo"});
  ASSERT_TRUE(here);
  expect_round_trip(*p, make_score_request());
  EXPECT_EQ(w.matched_count(), 1);
}

TEST_P(transport_pairs, matched_callbacks_and_clean_exit) {
  const Pair pr = GetParam();
  const int domain = 200 + pr.index;
  const std::string prefix = unique_prefix("match");
  auto probe =
      start_probe(pr.peer, domain, prefix,
                  {"--mode", "echo", "--participant-lease-ms", std::to_string(kLongLease.count())});
  ASSERT_TRUE(probe);
  auto p = tp::make_participant(pr.local, domain, local_options(prefix));
  std::atomic<int> writer_count{-1}, reader_count{-1}, writer_events{0};
  auto w = p->create_writer<tp::Statistics>(
      "req_fdp_statistics", tp::qos_for(tp::TopicKind::kStatistics), [&](const tp::MatchEvent& e) {
        writer_count = e.current_count;
        ++writer_events;
      });
  tp::ReaderCallbacks<tp::Statistics> cb;
  cb.on_matched = [&](const tp::MatchEvent& e) { reader_count = e.current_count; };
  auto r = p->create_reader<tp::Statistics>(cb, "rep_fdp_statistics");
  ASSERT_TRUE(tp::detail::poll_until([&] { return writer_count == 1 && reader_count == 1; }, 10s));
  EXPECT_EQ(w.matched_count(), 1);
  EXPECT_EQ(r.matched_count(), 1);
  // A peer that exits cleanly is unmatched at once, not when its (30 s) lease runs out: within
  // half the lease, however busy the machine.
  probe->write_line("exit");
  ASSERT_TRUE(probe->wait(20s));
  ASSERT_TRUE(tp::detail::poll_until([&] { return writer_count == 0 && reader_count == 0; },
                                     kLongLease / 2))
      << "a clean exit did not unmatch within half the peer's lease";
  EXPECT_GE(writer_events.load(), 2);
  EXPECT_EQ(w.matched_count(), 0);
}

TEST_P(transport_pairs, burst_within_depth_arrives_complete_and_in_order) {
  // 48 requests back to back (request topic depth 64): every echo arrives, in order.
  const Pair pr = GetParam();
  const int domain = 210 + pr.index;
  const std::string prefix = unique_prefix("burst");
  auto probe = start_probe(pr.peer, domain, prefix, {"--mode", "echo"});
  ASSERT_TRUE(probe);
  auto p = tp::make_participant(pr.local, domain, local_options(prefix));
  auto w = p->create_writer<tp::ScoreRequest>("req_fdp_score_request");
  auto r = p->create_reader<tp::ScoreRequest>({}, "rep_fdp_score_request");
  ASSERT_TRUE(w.wait_for_matched(1, 10s));
  ASSERT_TRUE(r.wait_for_matched(1, 10s));
  // Prime the path through these very endpoints until an echo comes back: then the probe's
  // reader has matched our writer and its writer our reader (a volatile reader may match after
  // the first samples).
  {
    std::optional<tp::Sample<tp::ScoreRequest>> primed;
    const auto until = std::chrono::steady_clock::now() + 20s;
    while (!primed && std::chrono::steady_clock::now() < until) {
      w.write(make_score_request());
      primed = r.take_wait(300ms);
    }
    ASSERT_TRUE(primed) << "no echo of the priming request within 20 s";
  }
  auto req = make_score_request();
  constexpr int kBurst = 48;
  for (int i = 0; i < kBurst; ++i) {
    req.request_id = 1000 + i;
    w.write(req);
  }
  std::vector<uint64_t> ids;
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  while (ids.size() < kBurst && std::chrono::steady_clock::now() < deadline) {
    auto s = r.take_wait(500ms);
    // A late duplicate echo of the priming request is not part of the burst.
    if (s && s->data.request_id != make_score_request().request_id) {
      ids.push_back(s->data.request_id);
    }
  }
  ASSERT_EQ(ids.size(), static_cast<size_t>(kBurst));
  for (int i = 0; i < kBurst; ++i) EXPECT_EQ(ids[i], 1000u + i) << "at " << i;
}

INSTANTIATE_TEST_SUITE_P(pairs, transport_pairs, ::testing::ValuesIn(kPairs), pair_name);

// Two participants of different vendors in this one process, same domain: both backends can
// live in one process (a graph tool may host both).
TEST(transport_in_process, both_vendors_in_one_process) {
  const int domain = 198;
  const std::string prefix = unique_prefix("inproc");
  auto fast = tp::make_participant(Vendor::kFastDds, domain, local_options(prefix));
  auto cyclone = tp::make_participant(Vendor::kCycloneDds, domain, local_options(prefix));
  auto w = fast->create_writer<tp::ControlCommand>();
  auto r = cyclone->create_reader<tp::ControlCommand>();
  ASSERT_TRUE(w.wait_for_matched(1, 10s));
  ASSERT_TRUE(r.wait_for_matched(1, 10s));
  std::optional<tp::Sample<tp::ControlCommand>> got;
  for (int i = 0; i < 30 && !got; ++i) {
    w.write(make_control());
    got = r.take_wait(200ms);
  }
  ASSERT_TRUE(got);
  expect_eq(make_control(), got->data);
}

// A reader callback that throws does not end the process (the exception would unwind into the
// middleware's thread: std::terminate); later samples are still delivered. Both vendors' readers.
TEST(transport_in_process, throwing_callback_is_contained) {
  for (const auto reader_vendor : {Vendor::kFastDds, Vendor::kCycloneDds}) {
    const int domain = reader_vendor == Vendor::kFastDds ? 154 : 155;
    const std::string prefix = unique_prefix("throw");
    const auto writer_vendor =
        reader_vendor == Vendor::kFastDds ? Vendor::kCycloneDds : Vendor::kFastDds;
    auto wp = tp::make_participant(writer_vendor, domain, local_options(prefix));
    auto rp = tp::make_participant(reader_vendor, domain, local_options(prefix));
    std::mutex mu;
    std::condition_variable cv;
    int calls = 0;
    tp::ReaderCallbacks<tp::ControlCommand> cb;
    cb.on_data = [&](const tp::ControlCommand&, const tp::SampleInfo& info) {
      if (!info.valid_data) return;
      {
        std::lock_guard<std::mutex> lock(mu);
        ++calls;
      }
      cv.notify_all();
      throw std::runtime_error("callback refuses the sample");
    };
    auto r = rp->create_reader<tp::ControlCommand>(cb);
    auto w = wp->create_writer<tp::ControlCommand>();
    ASSERT_TRUE(w.wait_for_matched(1, 10s));
    ASSERT_TRUE(r.wait_for_matched(1, 10s));
    // Three deliveries, each of which threw: the reader outlived every one.
    bool three = false;
    for (int i = 0; i < 50 && !three; ++i) {
      w.write(make_control());
      std::unique_lock<std::mutex> lock(mu);
      three = cv.wait_for(lock, 200ms, [&] { return calls >= 3; });
    }
    EXPECT_TRUE(three) << tp::to_string(reader_vendor) << " reader: " << calls << " deliveries";
  }
}

// Partitions separate graphs on one domain.
TEST(transport_in_process, partitions_separate) {
  const int domain = 199;
  const std::string prefix = unique_prefix("part");
  auto oa = local_options(prefix);
  oa.partition = "graph_a";
  auto ob = local_options(prefix);
  ob.partition = "graph_b";
  auto a = tp::make_participant(Vendor::kCycloneDds, domain, oa);
  auto b = tp::make_participant(Vendor::kFastDds, domain, ob);
  auto b_same = tp::make_participant(Vendor::kFastDds, domain, oa);
  auto w = a->create_writer<tp::EpisodeResult>();
  auto rb = b->create_reader<tp::EpisodeResult>();
  auto ra = b_same->create_reader<tp::EpisodeResult>();
  ASSERT_TRUE(w.wait_for_matched(1, 10s));
  std::optional<tp::Sample<tp::EpisodeResult>> got;
  for (int i = 0; i < 30 && !got; ++i) {
    w.write(make_episode());
    got = ra.take_wait(200ms);
  }
  ASSERT_TRUE(got);
  expect_eq(make_episode(), got->data);
  // By now discovery has run to the end on this domain (ra heard the writer), and the other
  // partition's reader never matched nor heard it.
  EXPECT_EQ(w.matched_count(), 1);
  EXPECT_EQ(rb.matched_count(), 0);
  EXPECT_FALSE(rb.take());
}

}  // namespace
}  // namespace fdp::testing
