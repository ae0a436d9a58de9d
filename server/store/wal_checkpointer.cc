#include "server/store/wal_checkpointer.h"

#include <sqlite3.h>

#include <utility>

#include "base/cpu_time.h"

namespace mmrl::store {

absl::StatusOr<std::unique_ptr<WalCheckpointer>> WalCheckpointer::Start(const std::string& path) {
  absl::StatusOr<Db> db = Db::Open(path, SQLITE_OPEN_READWRITE);
  if (!db.ok()) return db.status();
  // One read first: a connection opens the WAL only with its first read
  // transaction, and until then sqlite3_wal_checkpoint_v2 returns OK having
  // done nothing (the log and checkpointed counts -1, "not in WAL mode"), so
  // that the WAL grew to kInlinePages and the writer checkpointed inline.
  if (absl::StatusOr<int64_t> tables = db->QueryInt64("SELECT count(*) FROM sqlite_schema");
      !tables.ok()) {
    return tables.status();
  }
  std::unique_ptr<WalCheckpointer> c(new WalCheckpointer(std::move(*db)));
  c->thread_ = std::thread([p = c.get()] { p->Loop(); });
  return c;
}

WalCheckpointer::WalCheckpointer(Db db) : db_(std::move(db)) {}

WalCheckpointer::~WalCheckpointer() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stopping_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void WalCheckpointer::Request() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    requested_ = true;
  }
  cv_.notify_one();
}

int64_t WalCheckpointer::checkpoints() const {
  std::lock_guard<std::mutex> lock(mu_);
  return checkpoints_;
}

double WalCheckpointer::cpu_seconds() const {
  std::lock_guard<std::mutex> lock(mu_);
  return cpu_seconds_;
}

void WalCheckpointer::Loop() {
  std::unique_lock<std::mutex> lock(mu_);
  for (;;) {
    cv_.wait(lock, [&] { return requested_ || stopping_; });
    if (!requested_) return;  // stopping, nothing left to do
    requested_ = false;
    lock.unlock();
    const double start = ThreadCpuSeconds();
    // SQLITE_BUSY (another checkpoint is running, e.g. the writer's inline
    // one) and I/O errors leave the WAL as it is: the next request, or the
    // writer's inline checkpoint, tries again.
    (void)sqlite3_wal_checkpoint_v2(db_.get(), "main", SQLITE_CHECKPOINT_PASSIVE, nullptr, nullptr);
    const double spent = ThreadCpuSeconds() - start;
    lock.lock();
    ++checkpoints_;
    cpu_seconds_ += spent;
  }
}

}  // namespace mmrl::store
