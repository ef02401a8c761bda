#pragma once
// Network-namespace "hosts" for multi-host tests and benchmarks on one machine: N namespaces,
// each with one veth (10.<x>.<y>.<h>/24 inside, lo up) whose other end sits on a bridge in the
// root namespace. The bridge has no address, so the hosts reach each other and nothing else.
// Everything is removed in the destructor (processes left in a namespace are killed by pid), and
// leftovers of a crashed run with the same names are removed first. Needs root.
//
//   std::string why;
//   auto hosts = NetnsHosts::create(3, &why);
//   if (!hosts) GTEST_SKIP() << why;
//   ChildProcess p(hosts->exec_argv(0, {FDP_SIM_BIN, "worker", ...}));
//   hosts->cut(2); ...; hosts->restore(2);
#include <memory>
#include <string>
#include <vector>

namespace fdp::testing {

class NetnsHosts {
 public:
  // nullptr with the reason in `why` when namespaces cannot be made here (not root, or
  // `ip netns add` refused); throws fdp::Error when setting them up fails later on.
  static std::unique_ptr<NetnsHosts> create(int hosts, std::string* why);
  ~NetnsHosts();
  NetnsHosts(const NetnsHosts&) = delete;
  NetnsHosts& operator=(const NetnsHosts&) = delete;

  int size() const { return static_cast<int>(names_.size()); }
  // Hosts are numbered from 0.
  const std::string& name(int host) const;  // the namespace
  std::string address(int host) const;      // its IPv4 address
  std::vector<std::string> addresses() const;
  // `argv` run inside the host's namespace (`ip netns exec NAME argv...`).
  std::vector<std::string> exec_argv(int host, const std::vector<std::string>& argv) const;
  // Link down / up of the host's veth (its bridge end): the host is unreachable meanwhile, its
  // processes keep running.
  void cut(int host);
  void restore(int host);
  // Stops the bridge from forwarding multicast, so discovery has to use the unicast peers.
  void block_multicast();

 private:
  NetnsHosts() = default;
  void remove_all();
  std::string tag_;  // unique per process
  std::string bridge_;
  std::vector<std::string> names_, ports_;  // namespace, bridge-side veth
  int x_ = 0, y_ = 0;                       // subnet 10.x.y.0/24
};

// Runs argv (no shell), returns its exit status (-1 if it could not run) and, in `output`, what
// it printed on stdout and stderr.
int run_command(const std::vector<std::string>& argv, std::string* output = nullptr);

}  // namespace fdp::testing
