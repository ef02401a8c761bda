#pragma once
// Facts about this process that every fdp process reports (announcements, statistics).
#include <cstdint>
#include <string>

namespace fdp::process {

// Peak and current resident set size in bytes (VmHWM / VmRSS of /proc/self/status; 0 when
// unavailable).
int64_t peak_rss_bytes();
int64_t current_rss_bytes();
// Current resident set of another process (VmRSS of /proc/PID/status; 0 once it is gone).
int64_t current_rss_bytes(int pid);

// Scheduler state ('R', 'S', 'Z', ...) and parent of process PID, from /proc/PID/stat (its comm
// may hold spaces and parentheses); state '\0' once the process is gone.
struct State {
  char state = '\0';
  int parent = 0;
};
State state_of(int pid);

std::string hostname();
uint32_t pid();

// "<role>-<host>-<pid>": a process identity unique on the graph, readable in logs.
std::string make_id(const std::string& role);

}  // namespace fdp::process
