// The coordinator's notion of time, behind a seam so that lease expiry,
// retry limits and fencing are tested with a fake clock, without sleeping.
//
// Thread safety: NowMs() may be called from any thread.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>

namespace mmrl::farm {

class Clock {
 public:
  virtual ~Clock() = default;
  // Milliseconds on a monotonic time line (the origin is arbitrary).
  virtual int64_t NowMs() const = 0;
};

// std::chrono::steady_clock.
class SteadyClock final : public Clock {
 public:
  int64_t NowMs() const override {
    return std::chrono::duration_cast<std::chrono::milliseconds>(
               std::chrono::steady_clock::now().time_since_epoch())
        .count();
  }
};

// Time moves only when a test says so.
class FakeClock final : public Clock {
 public:
  explicit FakeClock(int64_t start_ms = 1000) : now_(start_ms) {}
  int64_t NowMs() const override { return now_.load(); }
  void Advance(int64_t ms) { now_ += ms; }

 private:
  std::atomic<int64_t> now_;
};

}  // namespace mmrl::farm
