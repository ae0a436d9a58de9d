// The coordinator's one SQLite writer: a thread that owns the ResultsStore
// and applies queued operations in batched transactions.
//
//   handlers --Submit(op)--> queue --writer thread--> RunBatch (one
//   transaction, a savepoint per op) --> each op's future gets its status
//
// A future becomes ready only after its transaction committed (or failed),
// so a handler that waits on it acknowledges only what is durable.
//
// Thread safety: Submit() from any thread. The store is touched only by the
// writer thread once Start() was called (before that, by the constructor's
// caller, e.g. to load state).
#pragma once

#include <atomic>
#include <condition_variable>
#include <deque>
#include <future>
#include <memory>
#include <mutex>
#include <thread>

#include "server/store/results_store.h"
#include "server/store/wal_checkpointer.h"

namespace mmrl::farm {

class StoreWriter {
 public:
  // Operations per transaction, at most.
  static constexpr size_t kMaxBatch = 512;

  // `checkpointer`, if given, is the one `store` delegates its checkpoints to
  // (ResultsStore::DelegateCheckpoints); it is destroyed after the store.
  explicit StoreWriter(std::unique_ptr<store::ResultsStore> store,
                       std::unique_ptr<store::WalCheckpointer> checkpointer = nullptr);
  ~StoreWriter();  // Stop()s
  StoreWriter(const StoreWriter&) = delete;
  StoreWriter& operator=(const StoreWriter&) = delete;

  // The store, for loading state before Start().
  store::ResultsStore& store() { return *store_; }

  void Start();
  // Applies what is queued, then joins the thread. Later Submit()s fail.
  void Stop();

  std::future<absl::Status> Submit(store::ResultsStore::Op op);

  // Transactions committed so far (for benchmarks and tests).
  int64_t transactions() const;
  // CPU time of the writer thread so far, s (its CLOCK_THREAD_CPUTIME_ID, as
  // of its last transaction; final once Stop() returned).
  double cpu_seconds() const { return cpu_ns_.load(std::memory_order_relaxed) * 1e-9; }
  // CPU time of the checkpointer's thread so far, s (0 without one).
  double checkpoint_cpu_seconds() const {
    return checkpointer_ ? checkpointer_->cpu_seconds() : 0.0;
  }

 private:
  void Loop();

  std::unique_ptr<store::WalCheckpointer> checkpointer_;  // outlives store_
  std::unique_ptr<store::ResultsStore> store_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  struct Item {
    store::ResultsStore::Op op;
    std::promise<absl::Status> done;
  };
  std::deque<Item> queue_;
  bool stopping_ = false;
  int64_t transactions_ = 0;
  std::atomic<int64_t> cpu_ns_{0};
  std::thread thread_;
};

}  // namespace mmrl::farm
