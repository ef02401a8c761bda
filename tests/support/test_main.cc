// GoogleTest main for every fdp test: thread count fixed (never implicit), fdp loggers quiet
// unless FDP_LOG_LEVEL says otherwise, any MuJoCo warning fails the test that caused it, and a
// test still running when its watchdog fires (FDP_TEST_WATCHDOG_S) prints its stacks and aborts.
#include <gtest/gtest.h>
#include <spdlog/sinks/base_sink.h>

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>

#include "common/log.h"
#include "common/runtime_env.h"
#include "tests/support/watchdog.h"

// MuJoCo's warning hook (mujoco.h), declared weak so that binaries not linked with MuJoCo see a
// null address instead of an undefined symbol.
extern "C" {
extern void (*mju_user_warning)(const char*) __attribute__((weak));
}

namespace {

void fail_on_mujoco_warning(std::string_view message) {
  ADD_FAILURE() << "MuJoCo warning: " << message;
}

// MuJoCo warnings before fdp::sim installs its own handler (sim_worker/task.cc).
void on_mujoco_warning(const char* message) { fail_on_mujoco_warning(message); }

// fdp::sim's handler logs each warning on the "sim" logger as "MuJoCo: <message>"; this sink
// fails the running test on such a line.
class MujocoWarningSink : public spdlog::sinks::base_sink<std::mutex> {
 protected:
  void sink_it_(const spdlog::details::log_msg& msg) override {
    const std::string_view payload(msg.payload.data(), msg.payload.size());
    if (payload.rfind("MuJoCo: ", 0) == 0) fail_on_mujoco_warning(payload.substr(8));
  }
  void flush_() override {}
};

void fail_tests_on_mujoco_warnings() {
  if (&mju_user_warning != nullptr) mju_user_warning = on_mujoco_warning;
  auto sim = fdp::log::get("sim");
  sim->sinks().push_back(std::make_shared<MujocoWarningSink>());
}

// ctest runs every test in its own process, two at a time, and testing::TempDir() is "/tmp/"
// for all of them: two CheckpointTest processes saving "/tmp/ckpt.pb" at once saw each other's
// temporary files. Each process gets a private directory (TempDir() reads TEST_TMPDIR on every
// call), named by its pid so a leftover points at the test that left it.
std::filesystem::path make_private_temp_dir() {
  const char* base = std::getenv("TEST_TMPDIR");
  if (base == nullptr || *base == '\0') base = std::getenv("TMPDIR");
  if (base == nullptr || *base == '\0') base = "/tmp";
  std::string tmpl = std::string(base) + "/fdp-test-" + std::to_string(::getpid()) + "-XXXXXX";
  if (::mkdtemp(tmpl.data()) == nullptr) {
    std::fprintf(stderr, "test_main: cannot create %s: %s\n", tmpl.c_str(), std::strerror(errno));
    std::exit(2);
  }
  ::setenv("TEST_TMPDIR", tmpl.c_str(), 1);
  return tmpl;
}

}  // namespace

int main(int argc, char** argv) {
  fdp::runtime::prepare_process(argv, {});
  if (!std::getenv("FDP_LOG_LEVEL")) fdp::log::set_level(spdlog::level::warn);
  // A level above warn would drop the "sim" logger's warnings before the sink sees them.
  auto sim = fdp::log::get("sim");
  if (sim->level() > spdlog::level::warn) sim->set_level(spdlog::level::warn);
  fail_tests_on_mujoco_warnings();
  testing::InitGoogleTest(&argc, argv);
  const auto temp_dir = make_private_temp_dir();
  const auto watchdog = fdp::testing::Watchdog::from_environment();
  const int rc = RUN_ALL_TESTS();
  std::error_code ignored;
  std::filesystem::remove_all(temp_dir, ignored);
  return rc;
}
