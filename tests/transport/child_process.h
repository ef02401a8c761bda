#pragma once
// A child process for tests and benchmarks: started with fork/exec, its stdin and stdout are
// pipes (a line protocol), its stderr is the parent's. Killed with SIGKILL when destroyed.
#include <sys/types.h>

#include <chrono>
#include <optional>
#include <string>
#include <vector>

namespace fdp::testing {

class ChildProcess {
 public:
  // argv[0] is the executable path; `env` ("NAME=value") is added to this process's
  // environment for the child. Throws fdp::Error if it cannot be started.
  explicit ChildProcess(const std::vector<std::string>& argv,
                        const std::vector<std::string>& env = {});
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const { return pid_; }
  // Next line of the child's stdout (without '\n'), or nullopt on timeout or end of file.
  std::optional<std::string> read_line(std::chrono::milliseconds timeout);
  // Reads lines until one equals `line`; false on timeout / end of file.
  bool expect_line(const std::string& line, std::chrono::milliseconds timeout);
  void write_line(const std::string& line);
  void close_stdin();
  void kill(int signal);
  // Waits for exit; returns the wait status, or nullopt on timeout.
  std::optional<int> wait(std::chrono::milliseconds timeout);

 private:
  pid_t pid_ = -1;
  int in_fd_ = -1;   // child's stdin (we write)
  int out_fd_ = -1;  // child's stdout (we read)
  std::string buffer_;
  bool reaped_ = false;
};

}  // namespace fdp::testing
