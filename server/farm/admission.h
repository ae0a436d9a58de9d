// Admission: a counting semaphore that refuses instead of waiting. The
// coordinator bounds how many SubmitSweep calls parse, expand and record a
// sweep at once with one (--max-concurrent-submits): a call over the limit
// is answered RESOURCE_EXHAUSTED at once rather than queued, so that waiting
// requests (each up to 1 MiB of JSON, and their expansions) cannot pile up.
//
// Thread safety: every method may be called from any thread.
#pragma once

#include <mutex>
#include <utility>

namespace mmrl::farm {

class Admission {
 public:
  // Holds one of the admission's slots until destroyed (or moved from).
  class Ticket {
   public:
    Ticket() = default;
    Ticket(Ticket&& other) noexcept : owner_(std::exchange(other.owner_, nullptr)) {}
    Ticket& operator=(Ticket&& other) noexcept {
      if (this != &other) {
        Release();
        owner_ = std::exchange(other.owner_, nullptr);
      }
      return *this;
    }
    Ticket(const Ticket&) = delete;
    Ticket& operator=(const Ticket&) = delete;
    ~Ticket() { Release(); }

    // True when this ticket holds a slot (TryEnter admitted the caller).
    explicit operator bool() const { return owner_ != nullptr; }
    void Release() {
      if (owner_ != nullptr) std::exchange(owner_, nullptr)->Leave();
    }

   private:
    friend class Admission;
    explicit Ticket(Admission* owner) : owner_(owner) {}
    Admission* owner_ = nullptr;
  };

  explicit Admission(int limit) : limit_(limit) {}
  Admission(const Admission&) = delete;
  Admission& operator=(const Admission&) = delete;

  // A ticket holding a slot when fewer than limit() are held; else an empty
  // ticket (false). Never waits.
  Ticket TryEnter() {
    std::lock_guard<std::mutex> lock(mu_);
    if (held_ >= limit_) return Ticket();
    ++held_;
    return Ticket(this);
  }

  int limit() const { return limit_; }
  int held() const {
    std::lock_guard<std::mutex> lock(mu_);
    return held_;
  }

 private:
  void Leave() {
    std::lock_guard<std::mutex> lock(mu_);
    --held_;
  }

  const int limit_;
  mutable std::mutex mu_;
  int held_ = 0;
};

}  // namespace mmrl::farm
