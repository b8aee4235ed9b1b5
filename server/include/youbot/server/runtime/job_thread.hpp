#pragma once
#include <pthread.h>
#include <time.h>

#include <condition_variable>
#include <deque>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <thread>

namespace youbot::server {

/// One thread running posted jobs in order (std::async would start a thread each): the task
/// runner's perception worker and its publisher.
class JobThread {
 public:
  JobThread(const JobThread&) = delete;
  JobThread& operator=(const JobThread&) = delete;
  JobThread() : thread_([this] { Run(); }) {
    if (pthread_getcpuclockid(thread_.native_handle(), &clock_) != 0) clock_ = CLOCK_MONOTONIC;
  }
  /// CPU time the thread has used [s] (the wall clock if the system has no such clock):
  /// what its answers cost on a computer of its own, whatever else a shared machine runs.
  double CpuSeconds() const {
    timespec t{};
    clock_gettime(clock_, &t);
    return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
  }
  ~JobThread() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
      jobs_.clear();  // their futures report broken promises; nobody waits on them any more
    }
    cv_.notify_all();
    thread_.join();
  }
  void Post(std::function<void()> job) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      jobs_.push_back(std::move(job));
    }
    cv_.notify_one();
  }
  /// Returns once every job posted before has run (not from the worker's own thread).
  void Drain() {
    auto done = std::make_shared<std::promise<void>>();
    auto drained = done->get_future();
    Post([done] { done->set_value(); });
    drained.wait();
  }

 private:
  void Run() {
    for (;;) {
      std::function<void()> job;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        cv_.wait(lock, [this] { return stop_ || !jobs_.empty(); });
        if (stop_) return;
        job = std::move(jobs_.front());
        jobs_.pop_front();
      }
      job();
    }
  }
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> jobs_;
  bool stop_ = false;
  std::thread thread_;
  clockid_t clock_ = CLOCK_MONOTONIC;
};

}  // namespace youbot::server
