// fdp_transport_probe: the peer process of the transport tests and benchmarks. Speaks a line
// protocol on stdin/stdout (diagnostics go to the "transport" logger on stderr).
//
//   fdp_transport_probe --dds V --domain D --prefix P --mode echo
//       For every message type: reads topic P+"req_"+<default topic> and writes each sample back
//       unchanged on P+"rep_"+<default topic>. Prints "READY"; exits on "exit" or end of input.
//   fdp_transport_probe --dds V --domain D --prefix P --mode announce --component N [...]
//       Publishes a ComponentAnnouncement (transient-local) for each N with this pid, then
//       prints "READY". Commands: "dispose N", "unregister N", "announce N VERSION", "exit";
//       each answered "OK <command>". "flood FIRST COUNT" announces COUNT invented indices from
//       FIRST on another writer (one that keeps 4x the instances ours do, as a hostile peer's
//       would), then disposes the odd and unregisters the even ones ("flood FIRST COUNT
//       nodispose": writes only).
//   --mode echo --echo-id I: ScoreRequest echoes become ScoreReply with component_index I on
//       P+"fdp_score_reply" (benchmark fan-out), read from P+"fdp_score_request".
//   --fastdds-shm: add Fast DDS's shared-memory transport (benchmark).
//   --participant-lease-ms L: the probe's participant lease (how long its peers keep it matched
//       after it dies), instead of the transport's default.
//   --secure DIR --role R: DDS-Security with role R's identity from DIR (make_pki.sh).
#include <unistd.h>

#include <cstdio>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "common/error.h"
#include "common/log.h"
#include "common/runtime_env.h"
#include "transport/participant.h"

namespace tp = fdp::transport;

namespace {

struct Args {
  tp::Vendor vendor = tp::Vendor::kFastDds;
  int domain = 0;
  std::string prefix;
  std::string mode = "echo";
  std::vector<uint32_t> components;
  int echo_id = -1;
  bool shm = false;
  int participant_lease_ms = 0;  // 0: the transport's default
  std::string secure_dir;
  std::string role;
};

Args parse(int argc, char** argv) {
  Args a;
  a.vendor = tp::vendor_from_args(argc, argv);
  for (int i = 1; i < argc; ++i) {
    std::string k = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) fdp::fail("{} needs a value", k);
      return argv[++i];
    };
    if (k == "--dds") {
      value();
    } else if (k == "--domain") {
      a.domain = std::stoi(value());
    } else if (k == "--prefix") {
      a.prefix = value();
    } else if (k == "--mode") {
      a.mode = value();
    } else if (k == "--component") {
      a.components.push_back(static_cast<uint32_t>(std::stoul(value())));
    } else if (k == "--fastdds-shm") {
      a.shm = true;
    } else if (k == "--echo-id") {
      a.echo_id = std::stoi(value());
    } else if (k == "--participant-lease-ms") {
      a.participant_lease_ms = std::stoi(value());
    } else if (k == "--secure") {
      a.secure_dir = value();
    } else if (k == "--role") {
      a.role = value();
    } else {
      fdp::fail("unknown argument {}", k);
    }
  }
  return a;
}

void say(const std::string& line) {
  std::fputs((line + "\n").c_str(), stdout);
  std::fflush(stdout);
}

// Keeps echo endpoints alive.
struct EchoSet {
  std::vector<std::shared_ptr<void>> keep;
};

template <typename T>
void add_echo(tp::Participant& p, EchoSet& set) {
  const std::string base = tp::MessageTraits<T>::kDefaultTopic;
  auto writer = std::make_shared<tp::Writer<T>>(p.create_writer<T>("rep_" + base));
  tp::ReaderCallbacks<T> cb;
  cb.on_data = [writer](const T& m, const tp::SampleInfo& info) {
    if (info.valid_data) writer->write(m);
  };
  auto reader = std::make_shared<tp::Reader<T>>(p.create_reader<T>(cb, "req_" + base));
  set.keep.push_back(writer);
  set.keep.push_back(reader);
}

tp::ComponentAnnouncement announcement(uint32_t component, uint64_t version) {
  tp::ComponentAnnouncement a;
  a.component_index = component;
  a.architecture_hash = 0xabcdef0123456789ull + component;
  a.parameter_version = version;
  a.frozen = component % 2 == 1;
  char host[256] = {};
  gethostname(host, sizeof host - 1);
  a.host = host;
  a.pid = static_cast<uint32_t>(getpid());
  a.state = tp::ComponentState::kServing;
  a.actor_id = "probe-" + std::to_string(getpid()) + "-" + std::to_string(component);
  return a;
}

int run(const Args& a) {
  tp::ParticipantOptions o;
  o.name = "probe-" + a.mode;
  o.topic_prefix = a.prefix;
  o.fastdds_shared_memory = a.shm;
  o.security_dir = a.secure_dir;
  o.security_role = a.role;
  if (a.participant_lease_ms > 0)
    o.participant_lease = std::chrono::milliseconds(a.participant_lease_ms);
  auto p = tp::make_participant(a.vendor, a.domain, o);
  EchoSet echoes;
  tp::Writer<tp::ComponentAnnouncement> ann;
  if (a.mode == "echo" && a.echo_id >= 0) {
    auto writer = std::make_shared<tp::Writer<tp::ScoreReply>>(p->create_writer<tp::ScoreReply>());
    const uint32_t id = static_cast<uint32_t>(a.echo_id);
    tp::ReaderCallbacks<tp::ScoreRequest> cb;
    cb.on_data = [writer, id](const tp::ScoreRequest& m, const tp::SampleInfo& info) {
      if (!info.valid_data) return;
      tp::ScoreReply r;
      r.router_id = m.router_id;
      r.request_id = m.request_id;
      r.step_index = m.step_index;
      r.component_index = id;
      r.eps = m.noisy_actions;
      r.eps_dims = m.action_dims;
      writer->write(r);
    };
    auto reader =
        std::make_shared<tp::Reader<tp::ScoreRequest>>(p->create_reader<tp::ScoreRequest>(cb));
    echoes.keep.push_back(writer);
    echoes.keep.push_back(reader);
  } else if (a.mode == "echo") {
    add_echo<tp::ActionRequest>(*p, echoes);
    add_echo<tp::ActionReply>(*p, echoes);
    add_echo<tp::ScoreRequest>(*p, echoes);
    add_echo<tp::ScoreReply>(*p, echoes);
    add_echo<tp::ComponentAnnouncement>(*p, echoes);
    add_echo<tp::ControlCommand>(*p, echoes);
    add_echo<tp::EpisodeRequest>(*p, echoes);
    add_echo<tp::EpisodeResult>(*p, echoes);
    add_echo<tp::Statistics>(*p, echoes);
    add_echo<tp::ParameterChunk>(*p, echoes);
  } else if (a.mode == "announce") {
    ann = p->create_writer<tp::ComponentAnnouncement>();
    for (uint32_t c : a.components) ann.write(announcement(c, 1));
  } else {
    fdp::fail("unknown --mode {} (echo|announce)", a.mode);
  }
  say("READY");
  std::vector<tp::Writer<tp::ComponentAnnouncement>> floods;
  std::string line;
  while (std::getline(std::cin, line)) {
    std::istringstream in(line);
    std::string cmd;
    in >> cmd;
    if (cmd == "exit") break;
    uint32_t c = 0;
    uint64_t v = 1;
    in >> c >> v;
    if (cmd == "flood" && ann) {
      std::string option;
      in >> option;
      auto qos = tp::qos_for(tp::TopicKind::kAnnouncement);
      qos.max_instances *= 4;
      auto flood = p->create_writer<tp::ComponentAnnouncement>(
          tp::MessageTraits<tp::ComponentAnnouncement>::kDefaultTopic, qos);
      flood.wait_for_matched(1, std::chrono::seconds(10));
      for (uint64_t i = 0; i < v; ++i) flood.write(announcement(c + i, 1));
      for (uint64_t i = 0; option != "nodispose" && i < v; ++i) {
        if (i % 2) {
          flood.dispose(announcement(c + i, 1));
        } else {
          flood.unregister(announcement(c + i, 1));
        }
      }
      // The writer stays, as a hostile peer's would: its instances stay registered.
      floods.push_back(std::move(flood));
    } else if (cmd == "dispose" && ann) {
      ann.dispose(announcement(c, 1));
    } else if (cmd == "unregister" && ann) {
      ann.unregister(announcement(c, 1));
    } else if (cmd == "announce" && ann) {
      ann.write(announcement(c, v));
    } else {
      say("ERROR " + line);
      continue;
    }
    say("OK " + line);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  fdp::runtime::prepare_process(argv, {});
  try {
    return run(parse(argc, argv));
  } catch (const std::exception& e) {
    fdp::log::get("transport")->error("probe: {}", e.what());
    return 1;
  }
}
