#pragma once
// fdp_launch under test: a scratch directory for graph files and shell-script "binaries", the
// launcher as a child process whose stdout lines are parsed ("started NAME.I pid P", ...).
#include <sys/types.h>

#include <chrono>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "tests/transport/child_process.h"

namespace fdp::testing {

// A fresh directory under /tmp, removed with its files when destroyed.
class ScratchDir {
 public:
  ScratchDir();
  ~ScratchDir();
  const std::string& path() const { return path_; }
  // Writes `text` to path()/name (mode 0755 if executable) and returns the full path.
  std::string write(const std::string& name, const std::string& text, bool executable = false);

 private:
  std::string path_;
};

// Reads a file's lines (empty when the file does not exist).
std::vector<std::string> read_lines(const std::string& path);

// Makes this process a child subreaper, so orphans (children of a killed launcher) are reparented
// here and reaped by process_alive (PID 1 of a container may never reap them).
void become_subreaper();

// True while `pid` exists and is not a zombie.
bool process_alive(pid_t pid);

class Launcher {
 public:
  Launcher(const std::string& binary, std::vector<std::string> args);
  // The first line (read so far, else read from now on) starting with `prefix`; nullopt on
  // timeout.
  std::optional<std::string> wait_for(const std::string& prefix, std::chrono::milliseconds timeout);
  // Reads stdout to the end or until `timeout`; every line is kept in lines().
  void read_all(std::chrono::milliseconds timeout);
  const std::vector<std::string>& lines() const { return lines_; }
  // "started NAME.I pid P" lines seen so far: label -> pids in start order.
  std::map<std::string, std::vector<pid_t>> started() const;
  std::vector<pid_t> all_pids() const;
  void signal(int sig) { child_.kill(sig); }
  // Exit status of the launcher (WEXITSTATUS, or 128+signal); nullopt on timeout.
  std::optional<int> wait_exit(std::chrono::milliseconds timeout);
  pid_t pid() const { return child_.pid(); }

 private:
  ChildProcess child_;
  std::vector<std::string> lines_;
};

}  // namespace fdp::testing
