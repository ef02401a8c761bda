#include "tests/deploy/launch_harness.h"

#include "common/process_info.h"

#include <signal.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "common/error.h"

namespace fdp::testing {

ScratchDir::ScratchDir() {
  char tmpl[] = "/tmp/fdp_launch_test_XXXXXX";
  if (!mkdtemp(tmpl)) throw Error("mkdtemp failed");
  path_ = tmpl;
}

ScratchDir::~ScratchDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

std::string ScratchDir::write(const std::string& name, const std::string& text, bool executable) {
  const std::string p = path_ + "/" + name;
  {
    std::ofstream out(p);
    out << text;
  }
  if (executable) chmod(p.c_str(), 0755);
  return p;
}

std::vector<std::string> read_lines(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::string> out;
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

void become_subreaper() { prctl(PR_SET_CHILD_SUBREAPER, 1); }

bool process_alive(pid_t pid) {
  waitpid(pid, nullptr, WNOHANG);  // an orphan reparented to us
  if (kill(pid, 0) != 0) return false;
  return process::state_of(pid).state != 'Z';
}

Launcher::Launcher(const std::string& binary, std::vector<std::string> args)
    : child_([&] {
        args.insert(args.begin(), binary);
        return args;
      }()) {}

std::optional<std::string> Launcher::wait_for(const std::string& prefix,
                                              std::chrono::milliseconds timeout) {
  for (const auto& l : lines_) {
    if (l.rfind(prefix, 0) == 0) return l;
  }
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (true) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return std::nullopt;
    auto line = child_.read_line(left);
    if (!line) return std::nullopt;
    lines_.push_back(*line);
    if (line->rfind(prefix, 0) == 0) return line;
  }
}

void Launcher::read_all(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (true) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return;
    auto line = child_.read_line(left);
    if (!line) return;
    lines_.push_back(*line);
  }
}

std::map<std::string, std::vector<pid_t>> Launcher::started() const {
  std::map<std::string, std::vector<pid_t>> out;
  for (const auto& l : lines_) {
    if (l.rfind("started ", 0) != 0) continue;
    std::istringstream ss(l);
    std::string word, label, pid_word;
    pid_t pid = 0;
    ss >> word >> label >> pid_word >> pid;
    out[label].push_back(pid);
  }
  return out;
}

std::vector<pid_t> Launcher::all_pids() const {
  std::vector<pid_t> out;
  for (const auto& [label, pids] : started()) out.insert(out.end(), pids.begin(), pids.end());
  return out;
}

std::optional<int> Launcher::wait_exit(std::chrono::milliseconds timeout) {
  auto status = child_.wait(timeout);
  if (!status) return std::nullopt;
  if (WIFEXITED(*status)) return WEXITSTATUS(*status);
  return 128 + WTERMSIG(*status);
}

}  // namespace fdp::testing
