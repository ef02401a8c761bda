#include "tests/multihost/netns.h"

#include <fmt/format.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <sstream>

#include "common/error.h"

namespace fdp::testing {
namespace {

// `ip` lives in /usr/sbin, which a test's PATH may lack.
std::string find_tool(const std::string& tool) {
  for (const char* dir : {"/usr/sbin/", "/sbin/", "/usr/bin/", "/bin/"}) {
    const std::string path = dir + tool;
    if (access(path.c_str(), X_OK) == 0) return path;
  }
  return tool;
}
const std::string& ip_tool() {
  static const std::string path = find_tool("ip");
  return path;
}
const std::string& bridge_tool() {
  static const std::string path = find_tool("bridge");
  return path;
}

std::string joined(const std::vector<std::string>& argv) {
  std::string s;
  for (const auto& a : argv) s += (s.empty() ? "" : " ") + a;
  return s;
}

// Runs a set-up step; failing is an error naming the command and what it said.
void must(const std::vector<std::string>& argv) {
  std::string out;
  const int status = run_command(argv, &out);
  if (status != 0) fail("netns: '{}' failed (status {}): {}", joined(argv), status, out);
}

}  // namespace

int run_command(const std::vector<std::string>& argv, std::string* output) {
  if (argv.empty()) return -1;
  // Built before the fork: the child of a threaded process must not allocate before exec.
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  int fds[2];
  if (pipe(fds) != 0) return -1;
  const pid_t pid = fork();
  if (pid < 0) {
    close(fds[0]);
    close(fds[1]);
    return -1;
  }
  if (pid == 0) {
    dup2(fds[1], 1);
    dup2(fds[1], 2);
    close(fds[0]);
    close(fds[1]);
    execvp(args[0], args.data());
    _exit(127);
  }
  close(fds[1]);
  std::string out;
  char buf[4096];
  for (ssize_t n; (n = read(fds[0], buf, sizeof buf)) != 0;) {
    if (n < 0) {
      if (errno == EINTR) continue;
      break;
    }
    out.append(buf, static_cast<size_t>(n));
  }
  close(fds[0]);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (output) *output = out;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::unique_ptr<NetnsHosts> NetnsHosts::create(int hosts, std::string* why) {
  if (hosts < 1 || hosts > 250) fail("netns: 1..250 hosts, got {}", hosts);
  if (geteuid() != 0) {
    *why = "network namespaces need root (euid " + std::to_string(geteuid()) + ")";
    return nullptr;
  }
  std::unique_ptr<NetnsHosts> h(new NetnsHosts());
  const int pid = static_cast<int>(getpid());
  h->tag_ = std::to_string(pid);
  // Interface names have at most 15 characters: "fdpbr" + pid (7 digits at most) fits.
  h->bridge_ = "fdpbr" + h->tag_;
  for (int i = 0; i < hosts; ++i) {
    h->names_.push_back(fmt::format("fdpmh{}h{}", h->tag_, i + 1));
    h->ports_.push_back(fmt::format("fdpv{}_{}", h->tag_, i + 1));
  }
  // The subnet only has to be unique per bridge, since nothing outside the namespaces has an
  // address on it; derived from the pid for readable logs.
  h->x_ = 100 + (pid >> 8) % 150;
  h->y_ = pid & 255;
  h->remove_all();  // a crashed earlier run of this pid
  std::string out;
  if (run_command({ip_tool(), "netns", "add", h->names_[0]}, &out) != 0) {
    *why = "'ip netns add' failed: " + out;
    h->names_.clear();  // nothing of ours to remove
    return nullptr;
  }
  must({ip_tool(), "link", "add", h->bridge_, "type", "bridge"});
  must({ip_tool(), "link", "set", h->bridge_, "up"});
  for (int i = 0; i < hosts; ++i) {
    const auto& ns = h->names_[i];
    const auto& port = h->ports_[i];
    const std::string inner = fmt::format("fdpn{}_{}", h->tag_, i + 1);
    if (i > 0) must({ip_tool(), "netns", "add", ns});
    must({ip_tool(), "link", "add", port, "type", "veth", "peer", "name", inner});
    must({ip_tool(), "link", "set", inner, "netns", ns});
    must({ip_tool(), "link", "set", port, "master", h->bridge_});
    must({ip_tool(), "link", "set", port, "up"});
    // Inside, the veth becomes eth0: the namespace's only network besides lo.
    must({ip_tool(), "-n", ns, "link", "set", inner, "name", "eth0"});
    must({ip_tool(), "-n", ns, "addr", "add", h->address(i) + "/24", "dev", "eth0"});
    must({ip_tool(), "-n", ns, "link", "set", "eth0", "up"});
    must({ip_tool(), "-n", ns, "link", "set", "lo", "up"});
  }
  return h;
}

NetnsHosts::~NetnsHosts() { remove_all(); }

void NetnsHosts::remove_all() {
  for (const auto& ns : names_) {
    // Whatever still runs in the namespace (a test that failed half-way) dies with it.
    std::string pids;
    if (run_command({ip_tool(), "netns", "pids", ns}, &pids) == 0) {
      std::istringstream in(pids);
      for (long pid; in >> pid;) ::kill(static_cast<pid_t>(pid), SIGKILL);
    }
    // Deleting the namespace deletes its veth end and with it the pair.
    run_command({ip_tool(), "netns", "del", ns});
  }
  for (const auto& port : ports_) run_command({ip_tool(), "link", "del", port});
  if (!bridge_.empty()) run_command({ip_tool(), "link", "del", bridge_});
}

const std::string& NetnsHosts::name(int host) const { return names_.at(host); }

std::string NetnsHosts::address(int host) const {
  if (host < 0 || host >= size()) fail("netns: no host {} (of {})", host, size());
  return fmt::format("10.{}.{}.{}", x_, y_, host + 1);
}

std::vector<std::string> NetnsHosts::addresses() const {
  std::vector<std::string> out;
  for (int i = 0; i < size(); ++i) out.push_back(address(i));
  return out;
}

std::vector<std::string> NetnsHosts::exec_argv(int host,
                                               const std::vector<std::string>& argv) const {
  std::vector<std::string> out = {ip_tool(), "netns", "exec", name(host)};
  out.insert(out.end(), argv.begin(), argv.end());
  return out;
}

void NetnsHosts::cut(int host) { must({ip_tool(), "link", "set", ports_.at(host), "down"}); }

void NetnsHosts::restore(int host) { must({ip_tool(), "link", "set", ports_.at(host), "up"}); }

void NetnsHosts::block_multicast() {
  // Without snooping the bridge floods multicast like broadcast, to ports with mcast_flood on.
  must({ip_tool(), "link", "set", bridge_, "type", "bridge", "mcast_snooping", "0"});
  for (const auto& port : ports_)
    must({bridge_tool(), "link", "set", "dev", port, "mcast_flood", "off"});
}

}  // namespace fdp::testing
