#include "server/farm/store_writer.h"

#include <pthread.h>

#include <vector>

#include "base/cpu_time.h"

namespace mmrl::farm {

StoreWriter::StoreWriter(std::unique_ptr<store::ResultsStore> store,
                         std::unique_ptr<store::WalCheckpointer> checkpointer)
    : checkpointer_(std::move(checkpointer)), store_(std::move(store)) {}

StoreWriter::~StoreWriter() { Stop(); }

void StoreWriter::Start() {
  thread_ = std::thread([this] {
    pthread_setname_np(pthread_self(), "mmrl-writer");  // for profiles and top -H
    Loop();
  });
}

void StoreWriter::Stop() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stopping_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  // Nothing may wait forever on an op that will never run.
  std::lock_guard<std::mutex> lock(mu_);
  for (Item& item : queue_) item.done.set_value(absl::UnavailableError("store writer stopped"));
  queue_.clear();
}

std::future<absl::Status> StoreWriter::Submit(store::ResultsStore::Op op) {
  std::promise<absl::Status> promise;
  std::future<absl::Status> future = promise.get_future();
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (stopping_) {
      promise.set_value(absl::UnavailableError("coordinator is shutting down"));
      return future;
    }
    queue_.push_back({std::move(op), std::move(promise)});
  }
  cv_.notify_one();
  return future;
}

int64_t StoreWriter::transactions() const {
  std::lock_guard<std::mutex> lock(mu_);
  return transactions_;
}

void StoreWriter::Loop() {
  std::vector<Item> batch;
  std::vector<store::ResultsStore::Op> ops;
  std::vector<absl::Status> results;
  for (;;) {
    batch.clear();
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
      if (queue_.empty()) return;  // stopping and drained
      while (!queue_.empty() && batch.size() < kMaxBatch) {
        batch.push_back(std::move(queue_.front()));
        queue_.pop_front();
      }
    }
    ops.clear();
    for (Item& item : batch) ops.push_back(std::move(item.op));
    const absl::Status commit = store_->RunBatch(ops, &results);
    {
      std::lock_guard<std::mutex> lock(mu_);
      ++transactions_;
    }
    cpu_ns_.store(static_cast<int64_t>(ThreadCpuSeconds() * 1e9), std::memory_order_relaxed);
    for (size_t i = 0; i < batch.size(); ++i) {
      batch[i].done.set_value(commit.ok() ? results[i] : commit);
    }
  }
}

}  // namespace mmrl::farm
