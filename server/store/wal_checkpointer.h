// Runs the WAL checkpoints of a results database on a thread and a connection
// of its own, so that the one writer never stops to copy the WAL back into the
// database file and fsync it (in `farm_bench ingest-raw` that copy took a
// third of the writer's time).
//
//   writer commits --WAL hook: >= kRequestPages--> Request() --> checkpointer
//   thread: sqlite3_wal_checkpoint_v2(PASSIVE) on its own connection
//
// PASSIVE never blocks the writer or a reader; it copies what no reader still
// needs. Should the WAL nevertheless reach kInlinePages (a reader holding an
// old snapshot, the checkpointer starved of CPU), the writer's hook
// checkpoints inline, as SQLite's own auto-checkpoint would: the WAL stays
// bounded either way. Durability is unchanged (synchronous=NORMAL: a commit
// survives a crash of the process; the checkpoint fsyncs as before).
//
// Thread safety: Request() from any thread; the rest from the owner's.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "absl/status/statusor.h"
#include "server/store/sqlite.h"

namespace mmrl::store {

class WalCheckpointer {
 public:
  // WAL pages after a commit at which a checkpoint is requested (SQLite's
  // default auto-checkpoint threshold).
  static constexpr int kRequestPages = 1000;
  // WAL pages at which the writer checkpoints inline (~64 MB of 4 KiB pages).
  static constexpr int kInlinePages = 16000;

  // Opens a connection to the database at `path` (which a ResultsStore has
  // opened and put in WAL mode) and starts the thread.
  static absl::StatusOr<std::unique_ptr<WalCheckpointer>> Start(const std::string& path);
  // Stops the thread after a last checkpoint of what was requested.
  ~WalCheckpointer();
  WalCheckpointer(const WalCheckpointer&) = delete;
  WalCheckpointer& operator=(const WalCheckpointer&) = delete;

  // Asks for a checkpoint soon; never blocks.
  void Request();
  // Checkpoints run so far (for tests and benchmarks).
  int64_t checkpoints() const;
  // CPU time the thread spent in them so far, s (its CLOCK_THREAD_CPUTIME_ID):
  // what the checkpoints take from the cores beside the writer.
  double cpu_seconds() const;

 private:
  explicit WalCheckpointer(Db db);
  void Loop();

  Db db_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  bool requested_ = false;
  bool stopping_ = false;
  int64_t checkpoints_ = 0;
  double cpu_seconds_ = 0;
  std::thread thread_;
};

}  // namespace mmrl::store
