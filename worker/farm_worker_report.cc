// The farm worker's reporting path: a group of finished runs is streamed
// (many trials per message) and then completed in one CompleteRun, or failed
// in one FailRun; transient failures are retried with backoff.
#include <algorithm>
#include <iostream>
#include <span>
#include <string>

#include "absl/strings/str_cat.h"
#include "server/farm/codec.h"
#include "worker/farm_worker_impl.h"

namespace mmrl::worker::internal {

absl::Status Worker::StreamAndComplete(std::vector<Outcome*>& ok, std::set<int64_t>* rejected,
                                       std::set<int64_t>* acked) {
  std::string worker_id;
  {
    std::lock_guard<std::mutex> lock(mu_);
    worker_id = worker_id_;
  }
  // Stream every trial, many per message.
  {
    auto ctx = Context();
    v1::StreamMetricsResponse resp;
    std::unique_ptr<grpc::ClientWriter<v1::MetricsBatch>> writer =
        stub_->StreamMetrics(ctx.get(), &resp);
    v1::MetricsBatch msg;
    msg.set_worker_id(worker_id);
    int rows = 0;
    bool write_ok = true;
    auto flush = [&] {
      if (msg.runs_size() == 0) return;
      write_ok = write_ok && writer->Write(msg);
      msg.clear_runs();
      rows = 0;
    };
    for (Outcome* o : ok) {
      const RunResult& r = *o->result;
      const size_t n = r.trials.size();
      const size_t chunk = static_cast<size_t>(std::max(1, options_.trials_per_message));
      for (size_t begin = 0; begin < n && write_ok; begin += chunk) {
        const size_t end = std::min(n, begin + chunk);
        v1::RunMetrics* m = msg.add_runs();
        m->set_run_id(o->run_id);
        m->set_epoch(o->epoch);
        farm::EncodeTrials(std::span(r.trials).subspan(begin, end - begin), m);
        // A run recorded as epochs: its epochs with its one trial.
        if (end == n) farm::EncodeEpochs(r.epochs, m);
        rows += static_cast<int>(end - begin);
        stats_.trials_sent += static_cast<int64_t>(end - begin);
        if (rows >= options_.trials_per_message) flush();
      }
      // Snapshots after the trials, in snapshot-only entries.
      for (size_t begin = 0; begin < r.snapshots.size();
           begin += static_cast<size_t>(farm::kMaxSnapshotsPerMessage)) {
        v1::RunMetrics* m = msg.add_runs();
        m->set_run_id(o->run_id);
        m->set_epoch(o->epoch);
        const size_t end = std::min(r.snapshots.size(),
                                    begin + static_cast<size_t>(farm::kMaxSnapshotsPerMessage));
        for (size_t k = begin; k < end; ++k)
          farm::EncodeSnapshot(r.snapshots[k], m->add_snapshots());
        flush();
      }
    }
    flush();
    if (write_ok) writer->WritesDone();
    const absl::Status s = FromGrpc(writer->Finish());
    if (!s.ok()) return s;
    for (const v1::RunAck& ack : resp.rejected()) rejected->insert(ack.run_id());
  }
  // Then commit them, acknowledged only once durable.
  v1::CompleteRunRequest req;
  req.set_worker_id(worker_id);
  for (Outcome* o : ok) {
    if (rejected->count(o->run_id) > 0) continue;
    v1::RunRef* ref = req.add_runs();
    ref->set_run_id(o->run_id);
    ref->set_epoch(o->epoch);
    const RunProvenance& p = o->result->provenance;
    ref->set_started_unix_ms(p.started_unix_ms);
    ref->set_finished_unix_ms(p.finished_unix_ms);
    ref->set_duration_s(p.duration_s);
  }
  if (req.runs_size() == 0) return absl::OkStatus();
  v1::CompleteRunResponse resp;
  const absl::Status s = FromGrpc(stub_->CompleteRun(Context().get(), req, &resp));
  if (!s.ok()) return s;
  int not_committed = 0;
  const v1::RunAck* first = nullptr;
  for (const v1::RunAck& ack : resp.acks()) {
    (ack.ok() ? acked : rejected)->insert(ack.run_id());
    if (!ack.ok() && first == nullptr) first = &ack;
    not_committed += ack.ok() ? 0 : 1;
  }
  // The run is dropped: the coordinator re-leases it (its data failed: an
  // attempt counted) or keeps it (its store cannot write: degraded).
  if (first != nullptr && !resp.has_degraded()) {  // else NoteDegraded says why
    std::cerr << "mmrl-worker: " << not_committed << " run(s) not committed, dropped; run "
              << first->run_id() << ": " << first->error() << "\n";
  }
  if (resp.has_degraded()) NoteDegraded(&resp.degraded(), options_.max_backoff_ms);
  return absl::OkStatus();
}

void Worker::Report(std::vector<Outcome>& batch) {
  std::vector<Outcome*> ok, failed;
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (Outcome& o : batch) {
      if (lost_.count(o.run_id) > 0) {
        ++stats_.runs_rejected;  // the coordinator already took it back
        continue;
      }
      (o.result.ok() ? ok : failed).push_back(&o);
    }
  }
  std::set<int64_t> rejected, acked;
  while (!ok.empty()) {
    rejected.clear();
    acked.clear();
    const absl::Status s = StreamAndComplete(ok, &rejected, &acked);
    if (s.ok()) {
      backoff_.Reset();
      last_contact_ = std::chrono::steady_clock::now();
      stats_.runs_completed += static_cast<int64_t>(acked.size());
      stats_.runs_rejected += static_cast<int64_t>(rejected.size());
      break;
    }
    if (!HandleFailure(s)) {
      std::cerr << "mmrl-worker: dropping " << ok.size() << " finished run(s): " << s << "\n";
      break;
    }
    bool reregister = false;
    {
      std::lock_guard<std::mutex> lock(mu_);
      reregister = need_register_;
    }
    if (reregister) {
      if (!Register().ok()) break;
      stats_.runs_rejected += static_cast<int64_t>(ok.size());
      break;  // the leases died with the old registration
    }
  }
  while (!failed.empty()) {
    v1::FailRunRequest req;
    {
      std::lock_guard<std::mutex> lock(mu_);
      req.set_worker_id(worker_id_);
    }
    for (Outcome* o : failed) {
      v1::RunFailure* f = req.add_runs();
      f->set_run_id(o->run_id);
      f->set_epoch(o->epoch);
      f->set_reason(std::string(o->result.status().message()).substr(0, 4000));
    }
    v1::FailRunResponse resp;
    const absl::Status s = FromGrpc(stub_->FailRun(Context().get(), req, &resp));
    if (s.ok()) {
      for (const v1::RunAck& ack : resp.acks())
        (ack.ok() ? stats_.runs_failed : stats_.runs_rejected)++;
      break;
    }
    if (!HandleFailure(s)) break;
    bool reregister = false;
    {
      std::lock_guard<std::mutex> lock(mu_);
      reregister = need_register_;
    }
    if (reregister) {
      if (Register().ok()) stats_.runs_rejected += static_cast<int64_t>(failed.size());
      break;
    }
  }
  std::lock_guard<std::mutex> lock(mu_);
  for (const Outcome& o : batch) {
    held_.erase(o.run_id);
    lost_.erase(o.run_id);
  }
}

}  // namespace mmrl::worker::internal
