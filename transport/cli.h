#pragma once
// Command-line flags shared by every DDS process (header-only; needs CLI11):
//   --dds fastdds|cyclonedds   (default: env FDP_DDS, else fastdds)
//   --domain D                 (default: env FDP_DDS_DOMAIN, else 0)
//   --topic-prefix P, --partition NAME, --dds-profile loopback|multi-interface,
//   --dds-interface ADDR (repeatable), --dds-peer ADDR (repeatable)
//   --secure DIR               DDS-Security with the graph's PKI (default: env FDP_DDS_SECURE)
//   --dds-shm                  Fast DDS: also shared memory to peers on this host
//
//   CLI::App app{"fdp_actor"};
//   fdp::transport::TransportFlags dds;
//   fdp::transport::add_transport_flags(app, dds);
//   CLI11_PARSE(app, argc, argv);
//   auto participant = dds.make_participant("actor", "actor-3");   // role, name
#include <CLI/CLI.hpp>

#include <cstdlib>
#include <string>
#include <vector>

#include "common/error.h"
#include "transport/participant.h"

namespace fdp::transport {

struct TransportFlags {
  std::string dds;  // empty: default_vendor()
  int domain = -1;  // -1: FDP_DDS_DOMAIN, else 0
  std::string topic_prefix;
  std::string partition;
  std::string profile = "loopback";
  std::vector<std::string> interfaces;
  std::vector<std::string> peers;
  std::string secure;  // empty: FDP_DDS_SECURE, else plain DDS
  bool shared_memory = false;

  Vendor vendor() const { return resolve_vendor(dds); }
  int domain_id() const {
    if (domain >= 0) return domain;
    if (const char* env = std::getenv("FDP_DDS_DOMAIN"); env && *env) {
      try {
        return std::stoi(env);
      } catch (const std::exception&) {
        fail("FDP_DDS_DOMAIN: expected a domain id 0..232, got '{}'", env);
      }
    }
    return 0;
  }
  std::string secure_dir() const {
    if (!secure.empty()) return secure;
    const char* env = std::getenv("FDP_DDS_SECURE");
    return env ? env : "";
  }
  // `role` (transport/security.h) picks the identity and grant in secure mode.
  ParticipantOptions options(const std::string& role, const std::string& name) const {
    ParticipantOptions o;
    o.name = name;
    o.security_dir = secure_dir();
    o.security_role = role;
    o.topic_prefix = topic_prefix;
    o.partition = partition;
    if (profile == "loopback") {
      o.profile = Profile::kLoopback;
    } else if (profile == "multi-interface") {
      o.profile = Profile::kMultiInterface;
    } else {
      fail("--dds-profile: expected loopback or multi-interface, got '{}'", profile);
    }
    o.interfaces = interfaces;
    o.peers = peers;
    if (shared_memory && vendor() != Vendor::kFastDds) {
      // Cyclone DDS 0.10.2 as Debian builds it has no shared-memory transport (no iceoryx).
      fail("--dds-shm: shared memory is a Fast DDS transport; this process uses {}",
           to_string(vendor()));
    }
    o.fastdds_shared_memory = shared_memory;
    return o;
  }
  std::shared_ptr<Participant> make_participant(const std::string& role,
                                                const std::string& name) const {
    return fdp::transport::make_participant(vendor(), domain_id(), options(role, name));
  }
};

inline void add_transport_flags(CLI::App& app, TransportFlags& f) {
  app.add_option("--dds", f.dds,
                 "DDS vendor: fastdds or cyclonedds (default: FDP_DDS, else fastdds)")
      ->check(CLI::IsMember({"fastdds", "cyclonedds"}));
  app.add_option("--domain", f.domain, "DDS domain id 0..232 (default: FDP_DDS_DOMAIN, else 0)")
      ->check(CLI::Range(0, 232));
  app.add_option("--topic-prefix", f.topic_prefix, "prefix of every topic name");
  app.add_option("--partition", f.partition, "DDS partition of every publisher and subscriber");
  app.add_option("--dds-profile", f.profile, "deploy/dds profile: loopback or multi-interface")
      ->check(CLI::IsMember({"loopback", "multi-interface"}));
  app.add_option("--dds-interface", f.interfaces, "interface for the multi-interface profile");
  app.add_option("--dds-peer", f.peers, "unicast discovery peer for the multi-interface profile");
  app.add_option("--secure", f.secure,
                 "DDS-Security folder (deploy/security/make_pki.sh; default: FDP_DDS_SECURE)");
  app.add_flag("--dds-shm", f.shared_memory,
               "Fast DDS only: also the shared-memory transport, used to reach Fast DDS peers on "
               "this host (UDP still reaches the others)");
}

}  // namespace fdp::transport
