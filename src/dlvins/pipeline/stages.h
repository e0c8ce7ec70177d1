#pragma once
/// \file
/// One stage abstraction for every schedule. A stage pulls items from the stage before it, runs a
/// body on each and emits any number of outputs; the last consumer pulls from the last stage.
/// Threaded: each stage runs on a thread of its own, its outputs in a bounded queue (blocking:
/// offline runs never drop data). Sequential: a stage runs on the consumer's thread when the
/// consumer pulls, so the same items reach the consumer in the same order (bit-identical runs).
/// One error path: the first exception of any stage (or of the consumer, through stop()) closes
/// every queue, the other stages end, and the consumer's pull or join() rethrows it. A sink is
/// a stage the consumer pushes into (the loop closer, fed by the estimator's keyframes).

#include <deque>
#include <exception>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <pthread.h>
#include <time.h>

#include "dlvins/pipeline/bounded_queue.h"

namespace dlvins::pipeline {

/// The next item of a stream, or nullopt at its end.
template <class T>
using Pull = std::function<std::optional<T>()>;
/// Hands an output on; false once the run is stopping (the body should return).
template <class T>
using Emit = std::function<bool(T&&)>;

enum class Schedule { Sequential, Threaded };

/// Names the calling thread "dlvins:<stage>" (at most 15 characters), as top -H, perf and gdb show it.
inline void nameThisThread(const std::string& stage) {
  const std::string name = ("dlvins:" + stage).substr(0, 15);
  pthread_setname_np(pthread_self(), name.c_str());
}

/// CPU time the calling thread has used so far [s].
inline double threadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

class StageGroup {
 public:
  explicit StageGroup(Schedule schedule) : schedule_(schedule) {}
  StageGroup(const StageGroup&) = delete;
  StageGroup& operator=(const StageGroup&) = delete;
  /// Stops and joins every stage (errors left unseen are dropped).
  ~StageGroup() {
    stop();
    threads_.clear();
  }

  Schedule schedule() const { return schedule_; }

  /// A stage named `name` that runs `body(item, emit)` for every item of `in`. Threaded, its
  /// outputs wait in a queue of `capacity`.
  template <class In, class Out>
  Pull<Out> stage(std::string name, Pull<In> in, std::function<void(In&, const Emit<Out>&)> body,
                  std::size_t capacity) {
    if (schedule_ == Schedule::Sequential) {
      auto buffer = std::make_shared<std::deque<Out>>();
      return [in = std::move(in), body = std::move(body), buffer]() -> std::optional<Out> {
        const Emit<Out> emit = [&](Out&& out) {
          buffer->push_back(std::move(out));
          return true;
        };
        while (buffer->empty()) {
          std::optional<In> item = in();
          if (!item) return std::nullopt;
          body(*item, emit);
        }
        Out out = std::move(buffer->front());
        buffer->pop_front();
        return out;
      };
    }
    auto queue = std::make_shared<BoundedQueue<Out>>(capacity < 1 ? 1 : capacity);
    {
      std::lock_guard lock(mutex_);
      closers_.push_back([queue] { queue->close(); });
    }
    threads_.emplace_back([this, name = std::move(name), in = std::move(in), body = std::move(body), queue] {
      nameThisThread(name);
      try {
        const Emit<Out> emit = [&](Out&& out) { return queue->push(std::move(out)); };
        while (!stopping()) {
          std::optional<In> item = in();
          if (!item) break;
          body(*item, emit);
        }
      } catch (...) {
        fail(std::current_exception());
      }
      queue->close();
      recordCpu(name);
    });
    return [this, queue]() -> std::optional<Out> {
      std::optional<Out> out = queue->pop();
      if (!out) rethrowError();
      return out;
    };
  }

  /// A sink named `name`: the stage at the end of a branch that the consumer pushes into (a loop
  /// closer fed by the estimator). Threaded: `body` runs on a thread of its own over a queue of
  /// `capacity`; sequential: on the pusher's thread, within push. finish() ends its input.
  template <class In>
  std::function<bool(In&&)> sink(std::string name, std::function<void(In&)> body, std::size_t capacity) {
    if (schedule_ == Schedule::Sequential)
      return [body = std::move(body)](In&& item) {
        body(item);
        return true;
      };
    auto queue = std::make_shared<BoundedQueue<In>>(capacity < 1 ? 1 : capacity);
    {
      std::lock_guard lock(mutex_);
      closers_.push_back([queue] { queue->close(); });
    }
    threads_.emplace_back([this, name = std::move(name), body = std::move(body), queue] {
      nameThisThread(name);
      try {
        while (std::optional<In> item = queue->pop()) body(*item);
      } catch (...) {
        fail(std::current_exception());
      }
      recordCpu(name);
    });
    return [this, queue](In&& item) {
      if (!queue->push(std::move(item))) {
        rethrowError();
        return false;
      }
      return true;
    };
  }

  /// The input has ended: every queue closes (a sink still works off what it holds), every stage
  /// is joined, and the first error of any of them is rethrown.
  void finish() {
    std::vector<std::function<void()>> closers;
    {
      std::lock_guard lock(mutex_);
      closers = closers_;
    }
    for (const auto& close : closers) close();
    join();
  }

  /// Stops and joins every stage without rethrowing (the consumer's own error is on its way).
  void abandon() noexcept {
    stop();
    for (auto& t : threads_)
      if (t.joinable()) t.join();
  }

  /// Ends the run early: every queue closes, so every stage ends at its next push or pull.
  void stop() {
    std::vector<std::function<void()>> closers;
    {
      std::lock_guard lock(mutex_);
      stopping_ = true;
      closers = closers_;
    }
    for (const auto& close : closers) close();
  }
  /// CPU time of every stage that ran on a thread of its own, by name, once it ended [s]
  /// (threaded schedule; sequential stages run on the consumer's thread and are not listed).
  std::map<std::string, double> cpuSeconds() {
    std::lock_guard lock(mutex_);
    return cpu_s_;
  }

  /// Joins every stage; rethrows the first error of any of them.
  void join() {
    for (auto& t : threads_)
      if (t.joinable()) t.join();
    rethrowError();
  }

 private:
  bool stopping() {
    std::lock_guard lock(mutex_);
    return stopping_;
  }
  void fail(std::exception_ptr e) {
    {
      std::lock_guard lock(mutex_);
      if (!error_) error_ = std::move(e);
    }
    stop();
  }
  void recordCpu(const std::string& name) {
    const double cpu = threadCpuSeconds();
    std::lock_guard lock(mutex_);
    cpu_s_[name] += cpu;
  }
  void rethrowError() {
    std::exception_ptr e;
    {
      std::lock_guard lock(mutex_);
      e = error_;
    }
    if (e) std::rethrow_exception(e);
  }

  Schedule schedule_;
  std::mutex mutex_;
  bool stopping_ = false;
  std::exception_ptr error_;
  std::vector<std::function<void()>> closers_;
  std::map<std::string, double> cpu_s_;
  std::vector<std::jthread> threads_;
};

/// Runs `consume` on every item of `in` on the caller's thread, then `at_end` (if given), then
/// finishes the group. An exception of `consume` or `at_end` stops the group before it
/// propagates; an exception of a stage is rethrown here.
template <class T>
void drain(StageGroup& group, const Pull<T>& in, const std::function<void(T&)>& consume,
           const std::function<void()>& at_end = {}) {
  try {
    while (std::optional<T> item = in()) consume(*item);
    if (at_end) at_end();
  } catch (...) {
    group.abandon();  // no stage outlives what it captured while this error unwinds
    throw;
  }
  group.finish();
}

}  // namespace dlvins::pipeline
