#pragma once
// Vendor-independent half of a reader: dispatch to the user's callbacks, the queue for take()
// (wake-ups for take_wait()), liveliness snapshot, and synthesized instance-state samples for
// keyed topics (see instance_tracker.h). Backends derive from it and supply vendor_take() and
// the three listener entry points.
#include <condition_variable>
#include <deque>
#include <exception>
#include <mutex>
#include <utility>

#include "common/log.h"
#include "transport/detail/endpoint.h"
#include "transport/detail/instance_tracker.h"
#include "transport/topics.h"

namespace fdp::transport::detail {

template <typename Plain>
class ReaderCore : public ReaderBase {
 public:
  explicit ReaderCore(ReaderHooks hooks) : hooks_(std::move(hooks)) {}

  bool take(void* sample, SampleInfo* info) override {
    return next(*static_cast<Plain*>(sample), *info);
  }
  LivelinessEvent liveliness() const override {
    std::lock_guard<std::mutex> lock(mutex_);
    return liveliness_;
  }
  bool wait_for_data(std::chrono::nanoseconds timeout) override {
    std::unique_lock<std::mutex> lock(mutex_);
    const bool woken = cv_.wait_for(lock, timeout, [&] { return pending_; });
    pending_ = false;
    return woken;
  }

 protected:
  // One sample from the middleware, converted; false if none.
  virtual bool vendor_take(Plain& p, SampleInfo& info) = 0;

  // Listener entry points (middleware threads).
  void data_available() {
    if (hooks_.on_data) {
      Plain p;
      SampleInfo info;
      while (next(p, info)) deliver(p, info);
      return;
    }
    signal();
  }
  void matched_changed(const MatchEvent& e, uint64_t publication) {
    if (hooks_.on_matched) hooks_.on_matched(e);
    if (e.current_count_change < 0) writer_lost(publication);
  }
  void liveliness_changed(const LivelinessEvent& e) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      liveliness_ = e;
    }
    if (hooks_.on_liveliness) hooks_.on_liveliness(e);
    if (e.not_alive_count_change > 0) writer_lost(e.publication);
  }

 private:
  // A callback's exception must not unwind into the middleware's thread: that is
  // std::terminate (or, through Cyclone's C frames, worse), so one bad sample would end the
  // process. It is logged and the next sample is delivered as usual.
  void deliver(const Plain& p, const SampleInfo& info) {
    try {
      hooks_.on_data(&p, info);
    } catch (const std::exception& e) {
      log::get("transport")
          ->error("{} reader: a callback failed on a sample: {}", MessageTraits<Plain>::kTypeName,
                  e.what());
    } catch (...) {
      log::get("transport")
          ->error("{} reader: a callback failed on a sample", MessageTraits<Plain>::kTypeName);
    }
  }

  void signal() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      pending_ = true;
    }
    cv_.notify_all();
  }

  // Synthesized samples are delivered on the calling (matched / liveliness) thread without
  // touching the middleware's reader, so this never waits on a lock the middleware may hold.
  void writer_lost(uint64_t publication) {
    if constexpr (MessageTraits<Plain>::kKeyed) {
      auto lost = tracker_.on_writer_lost(publication);
      if (lost.empty()) return;
      if (hooks_.on_data) {
        for (const auto& [p, info] : lost) deliver(p, info);
        return;
      }
      {
        std::lock_guard<std::mutex> lock(synth_mutex_);
        for (auto& x : lost) synthesized_.push_back(std::move(x));
      }
      signal();
    }
  }

  bool next(Plain& p, SampleInfo& info) {
    if constexpr (MessageTraits<Plain>::kKeyed) {
      std::lock_guard<std::mutex> lock(synth_mutex_);
      if (!synthesized_.empty()) {
        p = std::move(synthesized_.front().first);
        info = synthesized_.front().second;
        synthesized_.pop_front();
        return true;
      }
    }
    while (vendor_take(p, info)) {
      if constexpr (MessageTraits<Plain>::kKeyed) {
        if (!tracker_.on_sample(p, info)) continue;
      }
      return true;
    }
    return false;
  }

  ReaderHooks hooks_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  bool pending_ = false;
  LivelinessEvent liveliness_;
  std::mutex synth_mutex_;  // keyed topics only
  std::deque<std::pair<Plain, SampleInfo>> synthesized_;
  InstanceTracker<Plain> tracker_;
};

}  // namespace fdp::transport::detail
