// The coordinator's gRPC services end to end, in-process: real server on
// 127.0.0.1 port 0, real workers, a fake clock for lease expiry. What was
// written is read back through a separate raw sqlite3 connection.
#include "server/farm/coordinator.h"

#include <grpcpp/grpcpp.h>
#include <sqlite3.h>
#include <unistd.h>

#include <atomic>
#include <bit>
#include <filesystem>
#include <map>
#include <thread>

#include "absl/strings/str_cat.h"
#include "base/file.h"
#include "gtest/gtest.h"
#include "mmrl/v1/farm.grpc.pb.h"
#include "runner/config.h"
#include "runner/execute.h"
#include "runner/provenance.h"
#include "server/farm/auth.h"
#include "server/farm/codec.h"
#include "worker/farm_worker.h"

namespace mmrl::farm {
namespace {

constexpr char kToken[] = "test-token-123";
constexpr char kSweep[] = R"({"name":"e2e","studies":[{"experiment":"hunting",
  "agents":[{"agent":"flat-q"},{"agent":"cql"},{"agent":"mmrl"}],"seeds":2,"trials":60,
  "snapshot_trials":[30]}]})";

// The bytes of the database file and of its -wal (where the coordinator's
// writes go first): a dry run must leave both alone.
std::string ReadBytes(const std::string& path) {
  std::string bytes;
  for (const std::string& p : {path, path + "-wal"}) {
    absl::StatusOr<std::string> file = ReadFile(p);
    bytes += file.ok() ? *file : std::string("(none)");
    bytes += '|';
  }
  return bytes;
}

int64_t Count(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* stmt = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(db, sql.c_str(), -1, &stmt, nullptr), SQLITE_OK) << sql;
  int64_t v = -1;
  if (sqlite3_step(stmt) == SQLITE_ROW) v = sqlite3_column_int64(stmt, 0);
  sqlite3_finalize(stmt);
  sqlite3_close(db);
  return v;
}

class CoordinatorTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = std::filesystem::path(::testing::TempDir()) /
           ("mmrl_coord_" + std::string(info->name()) + "_" + std::to_string(getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    path_ = (dir_ / "farm.db").string();
  }
  void TearDown() override {
    coordinator_.reset();
    std::filesystem::remove_all(dir_);
  }

  void StartCoordinator(int max_message_bytes = 64 << 20, int64_t tick_ms = 5,
                        bool decide_loaded_claims = true) {
    CoordinatorOptions o;
    o.db_path = path_;
    o.token = kToken;
    o.tick_ms = tick_ms;
    o.decide_loaded_claims = decide_loaded_claims;
    o.scheduler.lease_ms = 1000;
    o.scheduler.max_attempts = 3;
    o.max_message_bytes = max_message_bytes;
    o.scheduler.max_run_bytes = budgets_.max_run_bytes;
    o.scheduler.max_worker_bytes = budgets_.max_worker_bytes;
    absl::StatusOr<std::unique_ptr<Coordinator>> c = Coordinator::Open(o, &clock_);
    ASSERT_TRUE(c.ok()) << c.status();
    coordinator_ = std::move(*c);
    absl::StatusOr<int> port = coordinator_->Start();
    ASSERT_TRUE(port.ok()) << port.status();
    channel_ = grpc::CreateChannel("127.0.0.1:" + std::to_string(*port),
                                   grpc::InsecureChannelCredentials());
    client_ = v1::FarmClient::NewStub(channel_);
    worker_ = v1::FarmWorker::NewStub(channel_);
  }

  std::unique_ptr<grpc::ClientContext> Ctx(const std::string& token = kToken) {
    auto ctx = std::make_unique<grpc::ClientContext>();
    ctx->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
    AttachToken(ctx.get(), token);
    return ctx;
  }

  grpc::Status Submit(const std::string& json, v1::SubmitSweepResponse* resp,
                      const std::string& token = kToken) {
    v1::SubmitSweepRequest req;
    req.set_sweep_json(json);
    return client_->SubmitSweep(Ctx(token).get(), req, resp);
  }

  // A worker of `threads` threads: it may hold 2 leases per thread.
  std::string Register(int threads = 1) {
    v1::RegisterRequest req;
    req.set_threads(threads);
    for (const std::string& f : TrialScalarFields()) req.add_trial_scalar_fields(f);
    for (const std::string& f : TrialModuleFields()) req.add_trial_module_fields(f);
    for (const std::string& f : TrialEpochFields()) req.add_trial_epoch_fields(f);
    v1::RegisterResponse resp;
    EXPECT_TRUE(worker_->Register(Ctx().get(), req, &resp).ok());
    return resp.worker_id();
  }

  // Streams the full, correct result of a leased run under (worker, epoch).
  grpc::Status StreamRun(const std::string& worker_id, const v1::Lease& lease,
                         v1::StreamMetricsResponse* resp) {
    absl::StatusOr<RunResult> r = runner::ExecuteRun(lease.spec());
    EXPECT_TRUE(r.ok());
    auto ctx = Ctx();
    auto writer = worker_->StreamMetrics(ctx.get(), resp);
    v1::MetricsBatch msg;
    msg.set_worker_id(worker_id);
    v1::RunMetrics* m = msg.add_runs();
    m->set_run_id(lease.run_id());
    m->set_epoch(lease.epoch());
    EncodeTrials(r->trials, m);
    for (const ModuleSnapshot& s : r->snapshots) EncodeSnapshot(s, m->add_snapshots());
    writer->Write(msg);
    writer->WritesDone();
    return writer->Finish();
  }

  v1::CompleteRunResponse Complete(const std::string& worker_id, const v1::Lease& lease) {
    v1::CompleteRunRequest req;
    req.set_worker_id(worker_id);
    v1::RunRef* ref = req.add_runs();
    ref->set_run_id(lease.run_id());
    ref->set_epoch(lease.epoch());
    v1::CompleteRunResponse resp;
    EXPECT_TRUE(worker_->CompleteRun(Ctx().get(), req, &resp).ok());
    return resp;
  }

  // One message for (run_id, epoch): trial `trial` of a hunting run with
  // `names` named scalars "junk_<first_name>".. (valid, but not what a run sends).
  static v1::MetricsBatch JunkMessage(const std::string& worker_id, int64_t run_id, int64_t epoch,
                                      int trial, int first_name, int names) {
    v1::MetricsBatch msg;
    msg.set_worker_id(worker_id);
    v1::RunMetrics* m = msg.add_runs();
    m->set_run_id(run_id);
    m->set_epoch(epoch);
    std::vector<TrialMetrics> trials(1);
    trials[0].trial = trial;
    EncodeTrials(trials, m);
    for (int j = 0; j < names; ++j) {
      v1::NamedColumn* c = m->add_named_scalars();
      c->set_name("junk_" + std::to_string(first_name + j));
      c->add_values(0.5);
    }
    return msg;
  }

  std::vector<v1::Lease> Lease(const std::string& worker_id, int n) {
    v1::LeaseRunsRequest req;
    req.set_worker_id(worker_id);
    req.set_max_runs(n);
    v1::LeaseRunsResponse resp;
    EXPECT_TRUE(worker_->LeaseRuns(Ctx().get(), req, &resp).ok());
    return {resp.leases().begin(), resp.leases().end()};
  }

  FakeClock clock_;
  SchedulerOptions budgets_;  // its max_run_bytes and max_worker_bytes
  std::filesystem::path dir_;
  std::string path_;
  std::unique_ptr<Coordinator> coordinator_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::FarmClient::Stub> client_;
  std::unique_ptr<v1::FarmWorker::Stub> worker_;
};

TEST_F(CoordinatorTest, WorkersProduceExactlyWhatExecuteRunProduces) {
  StartCoordinator();
  v1::SubmitSweepResponse resp;
  ASSERT_TRUE(Submit(kSweep, &resp).ok());
  EXPECT_EQ(resp.runs(), 6);
  EXPECT_TRUE(resp.created());
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM runs WHERE status = 'pending'"), 6);

  std::atomic<bool> stop{false};
  std::vector<std::thread> workers;
  for (int w = 0; w < 2; ++w) {
    workers.emplace_back([&] {
      worker::FarmWorkerOptions o;
      o.threads = 2;
      o.token = kToken;
      o.stop = &stop;
      o.trials_per_message = 7;  // many messages per run
      EXPECT_TRUE(worker::RunFarmWorker(channel_, o).ok());
    });
  }
  for (int i = 0; i < 2000 && !coordinator_->Idle(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  stop = true;
  for (std::thread& t : workers) t.join();
  ASSERT_TRUE(coordinator_->Idle());
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM runs WHERE status = 'done'"), 6);
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM trials"), 6 * 60);

  // Every stored value equals a fresh in-process ExecuteRun, bit for bit.
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open_v2(path_.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* runs = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(db, "SELECT run_id, config FROM runs", -1, &runs, nullptr),
            SQLITE_OK);
  int checked = 0;
  while (sqlite3_step(runs) == SQLITE_ROW) {
    const int64_t run_id = sqlite3_column_int64(runs, 0);
    absl::StatusOr<v1::RunSpec> spec =
        runner::FromJson(reinterpret_cast<const char*>(sqlite3_column_text(runs, 1)));
    ASSERT_TRUE(spec.ok());
    absl::StatusOr<RunResult> want = runner::ExecuteRun(*spec);
    ASSERT_TRUE(want.ok());
    sqlite3_stmt* t = nullptr;
    ASSERT_EQ(sqlite3_prepare_v2(db,
                                 "SELECT trial, steps, reward, terminated, condition FROM trials "
                                 "WHERE run_id = ?1 ORDER BY trial",
                                 -1, &t, nullptr),
              SQLITE_OK);
    sqlite3_bind_int64(t, 1, run_id);
    size_t k = 0;
    while (sqlite3_step(t) == SQLITE_ROW) {
      ASSERT_LT(k, want->trials.size());
      const TrialMetrics& m = want->trials[k++];
      EXPECT_EQ(sqlite3_column_int(t, 0), m.trial);
      EXPECT_EQ(sqlite3_column_int(t, 1), m.steps);
      EXPECT_EQ(std::bit_cast<uint64_t>(sqlite3_column_double(t, 2)),
                std::bit_cast<uint64_t>(m.reward));
      EXPECT_EQ(sqlite3_column_int(t, 3), m.terminated ? 1 : 0);
      EXPECT_EQ(sqlite3_column_int(t, 4), m.condition);
    }
    sqlite3_finalize(t);
    EXPECT_EQ(k, want->trials.size());
    size_t modules = 0;
    for (const TrialMetrics& m : want->trials) modules += m.responsibility.size();
    EXPECT_EQ(
        Count(path_, "SELECT count(*) FROM module_trials WHERE run_id = " + std::to_string(run_id)),
        static_cast<int64_t>(modules));
    EXPECT_EQ(
        Count(path_, "SELECT count(*) FROM snapshots WHERE run_id = " + std::to_string(run_id)),
        static_cast<int64_t>(want->snapshots.size()));
    ++checked;
  }
  sqlite3_finalize(runs);
  sqlite3_close(db);
  EXPECT_EQ(checked, 6);

  // Each run's provenance: this process's build and fingerprint (the
  // workers ran in it), the workers' thread count, the first attempt, timed.
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM provenance"), 6);
  EXPECT_EQ(Count(path_, absl::StrCat("SELECT count(*) FROM provenance WHERE fingerprint = '",
                                      runner::NumericsFingerprint(), "' AND git_commit = '",
                                      runner::ThisProcess()->git_commit, "' AND pid = ", getpid(),
                                      " AND threads = 2 AND attempt = 1 AND started_at <> '' AND "
                                      "started_at <= finished_at AND duration_s >= 0")),
            6);
}

// A worker's build comes with Register and its runs' timing with
// CompleteRun: both land in the provenance row. A worker that sends no build
// (an older one) commits runs of unknown provenance (no row). Bad values are
// INVALID_ARGUMENT and change nothing.
TEST_F(CoordinatorTest, CompleteRunRecordsTheWorkersBuildAndTheRunsTiming) {
  StartCoordinator();
  v1::SubmitSweepResponse resp;
  ASSERT_TRUE(Submit(R"({"name":"p","studies":[{"experiment":"hunting",
      "agents":[{"agent":"flat-q"}],"seeds":2,"trials":10}]})",
                     &resp)
                  .ok());
  v1::RegisterRequest reg;
  reg.set_threads(3);
  for (const std::string& f : TrialScalarFields()) reg.add_trial_scalar_fields(f);
  for (const std::string& f : TrialModuleFields()) reg.add_trial_module_fields(f);
  for (const std::string& f : TrialEpochFields()) reg.add_trial_epoch_fields(f);
  ProcessProvenance build;
  build.version = "9.9.9";
  build.git_commit = std::string(40, 'c');
  build.git_dirty = true;
  build.diff_hash = "feedfacefeedface";
  build.fingerprint = "abcdefabcdefabcd";
  build.host = "far-away";
  build.pid = 31337;
  EncodeBuild(build, reg.mutable_build());
  v1::RegisterResponse reg_resp;
  {
    v1::RegisterRequest bad = reg;
    bad.mutable_build()->set_flags(std::string(kMaxBuildFieldBytes + 1, 'x'));
    EXPECT_EQ(worker_->Register(Ctx().get(), bad, &reg_resp).error_code(),
              grpc::StatusCode::INVALID_ARGUMENT);
  }
  ASSERT_TRUE(worker_->Register(Ctx().get(), reg, &reg_resp).ok());
  const std::string w = reg_resp.worker_id();
  const std::vector<v1::Lease> leases = Lease(w, 1);
  ASSERT_EQ(leases.size(), 1u);
  v1::StreamMetricsResponse stream;
  ASSERT_TRUE(StreamRun(w, leases[0], &stream).ok());
  v1::CompleteRunRequest req;
  req.set_worker_id(w);
  v1::RunRef* ref = req.add_runs();
  ref->set_run_id(leases[0].run_id());
  ref->set_epoch(leases[0].epoch());
  ref->set_started_unix_ms(1797555723456);
  ref->set_finished_unix_ms(1797555723000);  // before the start
  ref->set_duration_s(0.25);
  v1::CompleteRunResponse done;
  EXPECT_EQ(worker_->CompleteRun(Ctx().get(), req, &done).error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM runs WHERE status = 'done'"), 0);
  ref->set_finished_unix_ms(1797555724000);
  ASSERT_TRUE(worker_->CompleteRun(Ctx().get(), req, &done).ok());
  ASSERT_TRUE(done.acks(0).ok()) << done.acks(0).error();
  EXPECT_EQ(Count(path_, absl::StrCat(
                             "SELECT count(*) FROM provenance WHERE run_id = ", leases[0].run_id(),
                             " AND version = '9.9.9' AND git_dirty = 1 AND diff_hash = "
                             "'feedfacefeedface' AND fingerprint = 'abcdefabcdefabcd' AND host = "
                             "'far-away' AND pid = 31337 AND threads = 3 AND attempt = 1 AND "
                             "started_at = '2026-12-18T01:02:03.456Z' AND finished_at = "
                             "'2026-12-18T01:02:04.000Z' AND duration_s = 0.25")),
            1);

  // An older worker: no build, no timing. (Sweep p is bound to the first
  // worker's fingerprint, so it leases a run of another sweep: one that is
  // not p's, as p's own flat-q seed 1 would be, at 10 trials.)
  ASSERT_TRUE(Submit(R"({"name":"p2","studies":[{"experiment":"hunting",
      "agents":[{"agent":"flat-q"}],"seeds":1,"trials":11}]})",
                     &resp)
                  .ok());
  const std::string old = Register();
  const std::vector<v1::Lease> more = Lease(old, 1);
  ASSERT_EQ(more.size(), 1u);
  ASSERT_TRUE(StreamRun(old, more[0], &stream).ok());
  ASSERT_TRUE(Complete(old, more[0]).acks(0).ok());
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM runs WHERE status = 'done'"), 2);
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM provenance"), 1);
}

// The version fence over gRPC: the first lease binds the sweep to its
// worker's fingerprint; a worker of other numerics (a test-only fingerprint in
// its Register) gets FAILED_PRECONDITION naming both, and nothing changes.
TEST_F(CoordinatorTest, AWorkerOfOtherNumericsIsRefusedLeasesOfABoundSweep) {
  StartCoordinator();
  v1::SubmitSweepResponse resp;
  ASSERT_TRUE(Submit(R"({"name":"fenced","studies":[{"experiment":"hunting",
      "agents":[{"agent":"flat-q"}],"seeds":3,"trials":10}]})",
                     &resp)
                  .ok());
  auto register_as = [&](const std::string& fingerprint) {
    v1::RegisterRequest reg;
    reg.set_threads(1);
    for (const std::string& f : TrialScalarFields()) reg.add_trial_scalar_fields(f);
    for (const std::string& f : TrialModuleFields()) reg.add_trial_module_fields(f);
    for (const std::string& f : TrialEpochFields()) reg.add_trial_epoch_fields(f);
    ProcessProvenance build = *runner::ThisProcess();
    build.fingerprint = fingerprint;
    EncodeBuild(build, reg.mutable_build());
    v1::RegisterResponse r;
    EXPECT_TRUE(worker_->Register(Ctx().get(), reg, &r).ok());
    return r.worker_id();
  };
  const std::string same = register_as(runner::NumericsFingerprint());
  const std::string other = register_as("0000000000000bad");
  ASSERT_EQ(Lease(same, 1).size(), 1u);
  v1::LeaseRunsRequest req;
  req.set_worker_id(other);
  req.set_max_runs(2);
  v1::LeaseRunsResponse leased;
  const grpc::Status s = worker_->LeaseRuns(Ctx().get(), req, &leased);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_NE(s.error_message().find(
                absl::StrCat("bound to numerics fingerprint ", runner::NumericsFingerprint())),
            std::string::npos)
      << s.error_message();
  EXPECT_NE(s.error_message().find("this worker has fingerprint 0000000000000bad"),
            std::string::npos)
      << s.error_message();
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM runs WHERE status = 'pending'"), 2);
  EXPECT_EQ(Lease(same, 1).size(), 1u);  // the bound build still leases
}

// One run per configuration and seed (schema v7): a second sweep that plans
// runs the first holds refers to them. The shared pending run is queued and
// leased once, its one commit counts as done in both sweeps' progress, and
// only the second sweep's own run is added to the store.
TEST_F(CoordinatorTest, TwoSweepsThatPlanOneRunShareItAndItRunsOnce) {
  StartCoordinator();
  v1::SubmitSweepResponse resp;
  ASSERT_TRUE(Submit(R"({"name":"first","studies":[{"experiment":"hunting",
      "agents":[{"agent":"flat-q"}],"seeds":2,"trials":10}]})",
                     &resp)
                  .ok());
  ASSERT_TRUE(Submit(R"({"name":"second","studies":[{"experiment":"hunting",
      "agents":[{"agent":"flat-q"}],"seeds":3,"trials":10}]})",
                     &resp)
                  .ok());
  EXPECT_EQ(resp.runs(), 3);
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM runs"), 3);
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM sweep_runs"), 5);
  const std::string w = Register(4);
  std::vector<v1::Lease> leases = Lease(w, 8);
  ASSERT_EQ(leases.size(), 3u);  // each run once
  v1::StreamMetricsResponse stream;
  for (const v1::Lease& lease : leases) {
    ASSERT_TRUE(StreamRun(w, lease, &stream).ok());
    ASSERT_TRUE(Complete(w, lease).acks(0).ok());
  }
  v1::GetStatusResponse status;
  ASSERT_TRUE(client_->GetStatus(Ctx().get(), v1::GetStatusRequest(), &status).ok());
  ASSERT_EQ(status.sweeps_size(), 2);
  for (const auto& [i, total] : {std::pair(0, 2), std::pair(1, 3)}) {
    EXPECT_EQ(status.sweeps(i).runs_total(), total) << status.sweeps(i).name();
    EXPECT_EQ(status.sweeps(i).runs_done(), total) << status.sweeps(i).name();
  }
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM runs WHERE status = 'done'"), 3);
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM trials"), 30);
}

// An adaptive sweep's next batch is planned when its last run settles, not at
// the next tick: with a tick of 10 minutes, the batch is queued at once.
TEST_F(CoordinatorTest, TheLastRunOfABatchWakesTheClaimsDecisionWithoutWaitingForTheTick) {
  StartCoordinator(64 << 20, /*tick_ms=*/600000);
  // A sign claim at alpha 0.01 cannot be decided before 7 seeds
  // (tests/claims/adaptive_test.cc): at 2 seeds it adds seeds 3-4.
  v1::SubmitSweepResponse resp;
  ASSERT_TRUE(Submit(R"({"name":"adaptive","studies":[{"experiment":"hunting",
      "agents":[{"agent":"flat-q"},{"agent":"cql"}],"seeds":{"min":2,"max":4,"batch":2},
      "trials":10}],"claims_alpha":0.01,"claims":[{"name":"flat-q-better",
      "statistic":{"kind":"FINAL"},"arm_a":{"agent":"flat-q"},"arm_b":{"agent":"cql"},
      "relation":"BETTER"}]})",
                     &resp)
                  .ok());
  ASSERT_EQ(resp.runs(), 4);
  const std::string w = Register(4);
  std::vector<v1::Lease> leases = Lease(w, 8);
  ASSERT_EQ(leases.size(), 4u);
  v1::StreamMetricsResponse stream;
  for (const v1::Lease& lease : leases) {
    ASSERT_TRUE(StreamRun(w, lease, &stream).ok());
    ASSERT_TRUE(Complete(w, lease).acks(0).ok());
  }
  int total = 0;
  for (int i = 0; i < 1000 && total != 8; ++i) {
    v1::GetStatusResponse status;
    ASSERT_TRUE(client_->GetStatus(Ctx().get(), v1::GetStatusRequest(), &status).ok());
    ASSERT_EQ(status.sweeps_size(), 1);
    total = status.sweeps(0).runs_total();
    if (total != 8) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(total, 8);
  EXPECT_EQ(Lease(w, 8).size(), 4u);  // seeds 3-4 of both arms
}

// Claims shown per sweep by GetStatus: name -> number of decided claims.
std::map<std::string, int> ClaimCounts(v1::FarmClient::Stub& client, grpc::ClientContext* ctx) {
  v1::GetStatusResponse status;
  EXPECT_TRUE(client.GetStatus(ctx, v1::GetStatusRequest(), &status).ok());
  std::map<std::string, int> counts;
  for (const v1::SweepStatus& s : status.sweeps()) counts[s.name()] = s.claims_size();
  return counts;
}

// Reopened, the coordinator decides the claims of every stored sweep (GetStatus
// shows them); with decide_loaded_claims off (mmrl local) only those of a sweep
// submitted again.
TEST_F(CoordinatorTest, LoadedSweepsClaimsAreDecidedAtOpenUnlessDeferredThenOnlyWhenSubmitted) {
  auto sweep = [](const std::string& name) {
    return absl::StrCat(R"({"name":")", name, R"(","studies":[{"experiment":"hunting",
        "agents":[{"agent":"flat-q"},{"agent":"cql"}],"seeds":2,"trials":10}],
        "claims":[{"name":"flat-q-better","statistic":{"kind":"FINAL"},
        "arm_a":{"agent":"flat-q"},"arm_b":{"agent":"cql"},"relation":"BETTER"}]})");
  };
  auto wait_for = [&](const std::map<std::string, int>& want) {
    std::map<std::string, int> got;
    for (int i = 0; i < 1000 && (got = ClaimCounts(*client_, Ctx().get())) != want; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return got;
  };
  StartCoordinator();
  v1::SubmitSweepResponse resp;
  ASSERT_TRUE(Submit(sweep("a"), &resp).ok());
  ASSERT_TRUE(Submit(sweep("b"), &resp).ok());  // the same 4 runs (linked)
  const std::string w = Register(4);
  v1::StreamMetricsResponse stream;
  for (const v1::Lease& lease : Lease(w, 8)) {
    ASSERT_TRUE(StreamRun(w, lease, &stream).ok());
    ASSERT_TRUE(Complete(w, lease).acks(0).ok());
  }
  const std::map<std::string, int> both = {{"a", 1}, {"b", 1}};
  EXPECT_EQ(wait_for(both), both);

  coordinator_.reset();
  StartCoordinator();
  EXPECT_EQ(wait_for(both), both);

  coordinator_.reset();
  StartCoordinator(64 << 20, 5, /*decide_loaded_claims=*/false);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));  // 20 ticks
  const std::map<std::string, int> none = {{"a", 0}, {"b", 0}};
  EXPECT_EQ(ClaimCounts(*client_, Ctx().get()), none);
  ASSERT_TRUE(Submit(sweep("a"), &resp).ok());
  EXPECT_FALSE(resp.created());
  const std::map<std::string, int> a_only = {{"a", 1}, {"b", 0}};
  EXPECT_EQ(wait_for(a_only), a_only);
}

TEST_F(CoordinatorTest, ResubmitCreatesNothingAGrownSweepQueuesItsNewRunsAChangedOneIsRefused) {
  StartCoordinator();
  v1::SubmitSweepResponse resp;
  v1::GetStatusResponse status;
  ASSERT_TRUE(Submit(kSweep, &resp).ok());
  ASSERT_TRUE(Submit(kSweep, &resp).ok());
  EXPECT_FALSE(resp.created());
  // One more seed: 3 more runs, recorded and queued beside the 6.
  std::string grown = kSweep;
  grown.replace(grown.find("\"seeds\":2"), 9, "\"seeds\":3");
  {
    // Its dry run says so and writes nothing.
    const std::string before = ReadBytes(path_);
    v1::SubmitSweepRequest req;
    req.set_sweep_json(grown);
    req.set_dry_run(true);
    v1::SubmitSweepResponse dry;
    ASSERT_TRUE(client_->SubmitSweep(Ctx().get(), req, &dry).ok());
    EXPECT_EQ(dry.runs_added(), 3);
    EXPECT_EQ(dry.runs_kept(), 6);
    EXPECT_EQ(dry.runs(), 9);
    EXPECT_NE(dry.plan_text().find("grows by 3 run(s); 6 stored run(s) kept (0 done, 6 not done)"),
              std::string::npos)
        << dry.plan_text();
    EXPECT_NE(dry.plan_text().find("+ studies[0] (hunting) hunting/mmrl/trials=60: seed 3 (1 run)"),
              std::string::npos)
        << dry.plan_text();
    EXPECT_EQ(Count(path_, "SELECT count(*) FROM runs"), 6);
    EXPECT_EQ(ReadBytes(path_), before);
    ASSERT_TRUE(client_->GetStatus(Ctx().get(), v1::GetStatusRequest(), &status).ok());
    EXPECT_EQ(status.sweeps(0).runs_total(), 6);
  }
  ASSERT_TRUE(Submit(grown, &resp).ok());
  EXPECT_FALSE(resp.created());
  EXPECT_EQ(resp.runs(), 9);
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM runs WHERE status = 'pending'"), 9);
  v1::GetStatusRequest status_req;
  status_req.set_name("e2e");
  ASSERT_TRUE(client_->GetStatus(Ctx().get(), status_req, &status).ok());
  ASSERT_EQ(status.sweeps_size(), 1);
  EXPECT_EQ(status.sweeps(0).runs_total(), 9);
  EXPECT_EQ(status.sweeps(0).runs_pending(), 9);
  // Any other change is refused naming the field; nothing is written.
  std::string changed = grown;
  changed.replace(changed.find("\"trials\":60"), 11, "\"trials\":61");
  grpc::Status s = Submit(changed, &resp);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::FAILED_PRECONDITION) << s.error_message();
  EXPECT_NE(s.error_message().find("studies[0].trials: 60 -> 61"), std::string::npos)
      << s.error_message();
  {
    // ... and so is its dry run, the same way.
    v1::SubmitSweepRequest req;
    req.set_sweep_json(changed);
    req.set_dry_run(true);
    grpc::Status dry = client_->SubmitSweep(Ctx().get(), req, &resp);
    EXPECT_EQ(dry.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
    EXPECT_EQ(dry.error_message(), s.error_message());
  }
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM runs"), 9);
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM sweeps"), 1);
}

TEST_F(CoordinatorTest, WrongOrMissingTokenIsUnauthenticatedAndWritesNothing) {
  StartCoordinator();
  v1::SubmitSweepResponse resp;
  EXPECT_EQ(Submit(kSweep, &resp, "").error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(Submit(kSweep, &resp, "test-token-124").error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(Submit(kSweep, &resp, "test-token-1234").error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  v1::RegisterRequest reg;
  reg.set_threads(1);
  v1::RegisterResponse reg_resp;
  EXPECT_EQ(worker_->Register(Ctx("nope").get(), reg, &reg_resp).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  v1::GetStatusResponse status;
  EXPECT_EQ(client_->GetStatus(Ctx("").get(), v1::GetStatusRequest(), &status).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM sweeps"), 0);
}

TEST_F(CoordinatorTest, StaleAttemptIsRejectedAndNewLeaseCommits) {
  StartCoordinator();
  v1::SubmitSweepResponse resp;
  ASSERT_TRUE(Submit(R"({"name":"one","studies":[{"experiment":"hunting",
      "agents":[{"agent":"mmrl"}],"seeds":1,"trials":20}]})",
                     &resp)
                  .ok());
  const std::string zombie = Register();
  const std::vector<v1::Lease> first = Lease(zombie, 4);
  ASSERT_EQ(first.size(), 1u);
  clock_.Advance(1001);  // the lease expires; the ticker re-queues it
  std::vector<v1::Lease> second;
  const std::string fresh = Register();
  for (int i = 0; i < 200 && second.empty(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    second = Lease(fresh, 4);
  }
  ASSERT_EQ(second.size(), 1u);
  EXPECT_EQ(second[0].epoch(), first[0].epoch() + 1);

  v1::StreamMetricsResponse stream;
  ASSERT_TRUE(StreamRun(zombie, first[0], &stream).ok());
  EXPECT_EQ(stream.rejected_size(), 1);
  EXPECT_EQ(stream.trials_accepted(), 0);
  v1::CompleteRunResponse done = Complete(zombie, first[0]);
  ASSERT_EQ(done.acks_size(), 1);
  EXPECT_FALSE(done.acks(0).ok());
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM trials"), 0);

  ASSERT_TRUE(StreamRun(fresh, second[0], &stream).ok());
  EXPECT_EQ(stream.trials_accepted(), 20);
  done = Complete(fresh, second[0]);
  EXPECT_TRUE(done.acks(0).ok()) << done.acks(0).error();
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM trials"), 20);
  EXPECT_EQ(Count(path_, "SELECT attempts FROM runs"), 1);
  // A late duplicate completion changes nothing.
  done = Complete(fresh, second[0]);
  EXPECT_FALSE(done.acks(0).ok());
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM trials"), 20);
}

// Issue 10 item 7: a run whose commit fails on its own data (two snapshots of
// one key) counts an attempt per failed commit, is leased again, and fails for
// good at max_attempts with the cause, persisted and shown by GetStatus.
TEST_F(CoordinatorTest, CommitThatFailsOnTheRunsDataCountsAttemptsUntilTheRunFails) {
  StartCoordinator();
  v1::SubmitSweepResponse resp;
  ASSERT_TRUE(Submit(R"({"name":"dup","studies":[{"experiment":"hunting",
      "agents":[{"agent":"mmrl"}],"seeds":1,"trials":10,"snapshot_trials":[5]}]})",
                     &resp)
                  .ok());
  // The run's snapshot rows fail in the store (a repeated snapshot key did,
  // before streamed metrics were checked; now the coordinator refuses that
  // when it is streamed).
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open_v2(path_.c_str(), &db, SQLITE_OPEN_READWRITE, nullptr), SQLITE_OK);
    sqlite3_busy_timeout(db, 5000);
    EXPECT_EQ(sqlite3_exec(db,
                           "CREATE TRIGGER injected_fault BEFORE INSERT ON snapshots "
                           "BEGIN SELECT RAISE(ABORT, 'injected constraint failure'); END;",
                           nullptr, nullptr, nullptr),
              SQLITE_OK)
        << sqlite3_errmsg(db);
    sqlite3_close(db);
  }
  const std::string w = Register();
  for (int attempt = 1; attempt <= 3; ++attempt) {
    const std::vector<v1::Lease> leases = Lease(w, 1);
    ASSERT_EQ(leases.size(), 1u) << "attempt " << attempt;
    v1::StreamMetricsResponse stream;
    ASSERT_TRUE(StreamRun(w, leases[0], &stream).ok());
    const v1::CompleteRunResponse done = Complete(w, leases[0]);
    ASSERT_EQ(done.acks_size(), 1);
    EXPECT_FALSE(done.acks(0).ok());
    EXPECT_NE(done.acks(0).error().find("injected constraint failure"), std::string::npos)
        << done.acks(0).error();
    EXPECT_FALSE(done.has_degraded());
  }
  EXPECT_TRUE(Lease(w, 1).empty());  // failed for good: never leased again
  v1::GetStatusResponse status;
  ASSERT_TRUE(client_->GetStatus(Ctx().get(), v1::GetStatusRequest(), &status).ok());
  ASSERT_EQ(status.sweeps_size(), 1);
  EXPECT_EQ(status.sweeps(0).runs_failed(), 1);
  ASSERT_EQ(status.sweeps(0).failures_size(), 1);
  EXPECT_NE(status.sweeps(0).failures(0).find("injected constraint failure"), std::string::npos)
      << status.sweeps(0).failures(0);
  EXPECT_FALSE(status.has_degraded());
  EXPECT_EQ(Count(path_,
                  "SELECT attempts FROM runs WHERE status = 'failed' AND "
                  "error LIKE '%commit failed%injected constraint failure%'"),
            3);
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM trials"), 0);

  // The fault gone, `mmrl retry` queues the run again: a new round, its
  // three attempts and error kept in `retries`, and it commits.
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open_v2(path_.c_str(), &db, SQLITE_OPEN_READWRITE, nullptr), SQLITE_OK);
    sqlite3_busy_timeout(db, 5000);
    EXPECT_EQ(sqlite3_exec(db, "DROP TRIGGER injected_fault", nullptr, nullptr, nullptr),
              SQLITE_OK);
    sqlite3_close(db);
  }
  v1::ResumeSweepRequest resume;
  resume.set_name("dup");
  v1::RequeueResponse requeued;
  grpc::Status s = client_->ResumeSweep(Ctx().get(), resume, &requeued);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::FAILED_PRECONDITION);  // failed, not cancelled
  EXPECT_NE(s.error_message().find("sweep 'dup' is not cancelled (1 runs: 0 done, 1 failed"),
            std::string::npos)
      << s.error_message();
  v1::RetrySweepRequest retry;
  retry.set_name("nope");
  EXPECT_EQ(client_->RetrySweep(Ctx().get(), retry, &requeued).error_code(),
            grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM retries"), 0);
  retry.set_name("dup");
  retry.set_failed_only(true);
  ASSERT_TRUE(client_->RetrySweep(Ctx().get(), retry, &requeued).ok());
  EXPECT_EQ(requeued.runs_queued(), 1);
  EXPECT_EQ(Count(path_,
                  "SELECT count(*) FROM retries WHERE retry = 1 AND command = 'retry' AND "
                  "status = 'failed' AND attempts = 3 AND error LIKE '%injected constraint%' "
                  "AND finished_at IS NOT NULL"),
            1);
  EXPECT_EQ(Count(path_,
                  "SELECT count(*) FROM runs WHERE status = 'pending' AND attempts = 0 AND "
                  "error IS NULL"),
            1);
  const std::vector<v1::Lease> leases = Lease(w, 1);
  ASSERT_EQ(leases.size(), 1u);
  v1::StreamMetricsResponse stream;
  ASSERT_TRUE(StreamRun(w, leases[0], &stream).ok());
  const v1::CompleteRunResponse done = Complete(w, leases[0]);
  ASSERT_EQ(done.acks_size(), 1);
  EXPECT_TRUE(done.acks(0).ok()) << done.acks(0).error();
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM runs WHERE status = 'done'"), 1);
  // Nothing failed is left to retry.
  s = client_->RetrySweep(Ctx().get(), retry, &requeued);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::FAILED_PRECONDITION) << s.error_message();
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM retries"), 1);
}

// A full store (the size limit, as a full disk) blames no run: the coordinator
// is degraded (GetStatus, LeaseRuns and CompleteRun say so), leases nothing,
// keeps the failed commit, and commits it once space returns.
TEST_F(CoordinatorTest, FullStoreDegradesWithoutBlamingRunsAndRecoversWhenSpaceReturns) {
  StartCoordinator();
  v1::SubmitSweepResponse resp;
  ASSERT_TRUE(Submit(R"({"name":"full","studies":[{"experiment":"hunting",
      "agents":[{"agent":"mmrl"}],"seeds":3,"trials":400}]})",
                     &resp)
                  .ok());
  ASSERT_TRUE(coordinator_->SetMaxDbBytes(1).ok());  // not a page more than now
  const std::string w = Register();
  const std::vector<v1::Lease> leases = Lease(w, 1);
  ASSERT_EQ(leases.size(), 1u);
  v1::StreamMetricsResponse stream;
  ASSERT_TRUE(StreamRun(w, leases[0], &stream).ok());
  const v1::CompleteRunResponse done = Complete(w, leases[0]);
  ASSERT_EQ(done.acks_size(), 1);
  EXPECT_FALSE(done.acks(0).ok());
  ASSERT_TRUE(done.has_degraded());
  EXPECT_NE(done.degraded().cause().find("full"), std::string::npos) << done.degraded().cause();

  v1::GetStatusResponse status;
  ASSERT_TRUE(client_->GetStatus(Ctx().get(), v1::GetStatusRequest(), &status).ok());
  ASSERT_TRUE(status.has_degraded());
  EXPECT_GT(status.degraded().since_unix_ms(), 0);
  EXPECT_EQ(status.sweeps(0).runs_failed(), 0);
  EXPECT_EQ(status.sweeps(0).runs_running(), 1);  // parked, not lost
  v1::LeaseRunsRequest lreq;
  lreq.set_worker_id(w);
  lreq.set_max_runs(1);
  v1::LeaseRunsResponse lresp;
  ASSERT_TRUE(worker_->LeaseRuns(Ctx().get(), lreq, &lresp).ok());
  EXPECT_EQ(lresp.leases_size(), 0);
  EXPECT_TRUE(lresp.has_degraded());
  EXPECT_GT(lresp.retry_after_ms(), 0);
  // Still full at the next probe: still degraded, nothing blamed.
  clock_.Advance(1000);
  coordinator_->Tick();
  ASSERT_TRUE(client_->GetStatus(Ctx().get(), v1::GetStatusRequest(), &status).ok());
  EXPECT_TRUE(status.has_degraded());
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM runs WHERE status = 'done'"), 0);

  ASSERT_TRUE(coordinator_->SetMaxDbBytes(0).ok());  // space returns
  clock_.Advance(1000);
  // The probe (the ticker's, every tick_ms) retries the parked commit.
  for (int i = 0; i < 400; ++i) {
    ASSERT_TRUE(client_->GetStatus(Ctx().get(), v1::GetStatusRequest(), &status).ok());
    if (!status.has_degraded() && status.sweeps(0).runs_done() == 1) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_FALSE(status.has_degraded());
  EXPECT_EQ(status.sweeps(0).runs_done(), 1);
  EXPECT_EQ(status.sweeps(0).runs_failed(), 0);
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM trials WHERE run_id = " +
                             std::to_string(leases[0].run_id())),
            400);
  EXPECT_EQ(Count(path_,
                  "SELECT attempts FROM runs WHERE run_id = " + std::to_string(leases[0].run_id())),
            0);
  EXPECT_EQ(Lease(w, 2).size(), 2u);
}

TEST_F(CoordinatorTest, BadInputIsInvalidArgumentAndWritesNothing) {
  StartCoordinator(/*max_message_bytes=*/256 * 1024);
  v1::SubmitSweepResponse resp;
  EXPECT_EQ(Submit("{", &resp).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(Submit(R"({"name":"x","studies":[]})", &resp).error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(Submit(std::string(300 * 1024, ' '), &resp).error_code(),
            grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM sweeps"), 0);

  ASSERT_TRUE(Submit(R"({"name":"one","studies":[{"experiment":"hunting",
      "agents":[{"agent":"flat-q"}],"seeds":1,"trials":10}]})",
                     &resp)
                  .ok());
  const std::string w = Register();
  v1::LeaseRunsRequest lease_req;
  lease_req.set_worker_id(w);
  lease_req.set_max_runs(0);
  v1::LeaseRunsResponse lease_resp;
  EXPECT_EQ(worker_->LeaseRuns(Ctx().get(), lease_req, &lease_resp).error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);
  lease_req.set_worker_id("w999.unknown");
  lease_req.set_max_runs(1);
  EXPECT_EQ(worker_->LeaseRuns(Ctx().get(), lease_req, &lease_resp).error_code(),
            grpc::StatusCode::NOT_FOUND);
  v1::RegisterRequest reg;
  reg.set_threads(1);
  reg.add_trial_scalar_fields("steps");  // a version skew
  v1::RegisterResponse reg_resp;
  EXPECT_EQ(worker_->Register(Ctx().get(), reg, &reg_resp).error_code(),
            grpc::StatusCode::FAILED_PRECONDITION);

  const std::vector<v1::Lease> leases = Lease(w, 1);
  ASSERT_EQ(leases.size(), 1u);
  {  // a malformed batch: a column too short
    v1::StreamMetricsResponse stream;
    auto ctx = Ctx();
    auto writer = worker_->StreamMetrics(ctx.get(), &stream);
    v1::MetricsBatch msg;
    msg.set_worker_id(w);
    v1::RunMetrics* m = msg.add_runs();
    m->set_run_id(leases[0].run_id());
    m->set_epoch(leases[0].epoch());
    std::vector<TrialMetrics> trials(10);
    for (int i = 0; i < 10; ++i) trials[static_cast<size_t>(i)].trial = i + 1;
    EncodeTrials(trials, m);
    m->mutable_scalars(1)->mutable_values()->RemoveLast();
    writer->Write(msg);
    writer->WritesDone();
    EXPECT_EQ(writer->Finish().error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  }
  v1::CompleteRunResponse done = Complete(w, leases[0]);
  EXPECT_FALSE(done.acks(0).ok());  // nothing was buffered: incomplete
  {                                 // an oversized message
    v1::StreamMetricsResponse stream;
    auto ctx = Ctx();
    auto writer = worker_->StreamMetrics(ctx.get(), &stream);
    v1::MetricsBatch msg;
    msg.set_worker_id(std::string(300 * 1024, 'x'));
    writer->Write(msg);
    writer->WritesDone();
    EXPECT_EQ(writer->Finish().error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  }
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM trials"), 0);
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM runs WHERE status = 'done'"), 0);
}

TEST_F(CoordinatorTest, RestartRequeuesLeasedRunsWithHigherEpochs) {
  StartCoordinator();
  v1::SubmitSweepResponse resp;
  ASSERT_TRUE(Submit(kSweep, &resp).ok());
  const std::string w = Register(/*threads=*/2);
  const std::vector<v1::Lease> before = Lease(w, 3);
  ASSERT_EQ(before.size(), 3u);
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM runs WHERE status = 'running'"), 3);
  coordinator_.reset();
  StartCoordinator();
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM runs WHERE status = 'running'"), 0);
  // The old worker id is unknown now.
  v1::LeaseRunsRequest req;
  req.set_worker_id(w);
  req.set_max_runs(1);
  v1::LeaseRunsResponse lr;
  EXPECT_EQ(worker_->LeaseRuns(Ctx().get(), req, &lr).error_code(), grpc::StatusCode::NOT_FOUND);
  const std::vector<v1::Lease> after = Lease(Register(/*threads=*/3), 6);
  ASSERT_EQ(after.size(), 6u);
  for (const v1::Lease& a : after) {
    for (const v1::Lease& b : before) {
      if (a.run_id() == b.run_id()) {
        EXPECT_GT(a.epoch(), b.epoch());
      }
    }
  }
}

TEST_F(CoordinatorTest, CancelStopsASweep) {
  StartCoordinator();
  v1::SubmitSweepResponse resp;
  ASSERT_TRUE(Submit(kSweep, &resp).ok());
  v1::CancelSweepRequest req;
  req.set_name("e2e");
  v1::CancelSweepResponse cancel;
  ASSERT_TRUE(client_->CancelSweep(Ctx().get(), req, &cancel).ok());
  EXPECT_EQ(cancel.runs_cancelled(), 6);
  EXPECT_TRUE(Lease(Register(), 6).empty());
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM runs WHERE status = 'cancelled'"), 6);
  req.set_name("nope");
  EXPECT_EQ(client_->CancelSweep(Ctx().get(), req, &cancel).error_code(),
            grpc::StatusCode::NOT_FOUND);
}

// `mmrl resume` re-opens a cancelled sweep: its cancelled runs are queued
// again (each with a `retries` row), its done run kept; a sweep with nothing
// cancelled is FAILED_PRECONDITION, an unknown one NOT_FOUND, nothing changed.
TEST_F(CoordinatorTest, ResumeRequeuesTheCancelledRunsAndKeepsTheDoneOnes) {
  StartCoordinator();
  v1::SubmitSweepResponse resp;
  ASSERT_TRUE(Submit(kSweep, &resp).ok());
  const std::string w = Register(3);
  std::vector<v1::Lease> leases = Lease(w, 1);
  ASSERT_EQ(leases.size(), 1u);
  v1::StreamMetricsResponse stream;
  ASSERT_TRUE(StreamRun(w, leases[0], &stream).ok());
  ASSERT_TRUE(Complete(w, leases[0]).acks(0).ok());
  const int64_t trials = Count(path_, "SELECT count(*) FROM trials");
  v1::ResumeSweepRequest resume;
  resume.set_name("e2e");
  v1::RequeueResponse requeued;
  EXPECT_EQ(client_->ResumeSweep(Ctx().get(), resume, &requeued).error_code(),
            grpc::StatusCode::FAILED_PRECONDITION);  // not cancelled
  v1::CancelSweepRequest cancel_req;
  cancel_req.set_name("e2e");
  v1::CancelSweepResponse cancel;
  ASSERT_TRUE(client_->CancelSweep(Ctx().get(), cancel_req, &cancel).ok());
  EXPECT_EQ(cancel.runs_cancelled(), 5);
  EXPECT_TRUE(Lease(w, 6).empty());
  resume.set_name("nope");
  EXPECT_EQ(client_->ResumeSweep(Ctx().get(), resume, &requeued).error_code(),
            grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM retries"), 0);
  resume.set_name("e2e");
  ASSERT_TRUE(client_->ResumeSweep(Ctx().get(), resume, &requeued).ok());
  EXPECT_EQ(requeued.runs_queued(), 5);
  EXPECT_EQ(requeued.runs_done(), 1);
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM runs WHERE status = 'pending'"), 5);
  EXPECT_EQ(Count(path_,
                  "SELECT count(*) FROM retries WHERE command = 'resume' AND status = "
                  "'cancelled' AND retry = 1"),
            5);
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM trials"), trials);  // the done run is kept
  EXPECT_EQ(Lease(w, 6).size(), 5u);
  v1::GetStatusResponse status;
  ASSERT_TRUE(client_->GetStatus(Ctx().get(), v1::GetStatusRequest(), &status).ok());
  EXPECT_EQ(status.sweeps(0).runs_running(), 5);
  EXPECT_EQ(status.sweeps(0).runs_done(), 1);
  EXPECT_EQ(status.sweeps(0).runs_cancelled(), 0);
  // Running again: nothing cancelled, nothing to resume.
  EXPECT_EQ(client_->ResumeSweep(Ctx().get(), resume, &requeued).error_code(),
            grpc::StatusCode::FAILED_PRECONDITION);
}

TEST_F(CoordinatorTest, NonLoopbackWithoutTokenIsRefused) {
  CoordinatorOptions o;
  o.db_path = path_;
  o.listen = "0.0.0.0:0";
  absl::StatusOr<std::unique_ptr<Coordinator>> c = Coordinator::Open(o, &clock_);
  ASSERT_TRUE(c.ok());
  absl::StatusOr<int> port = (*c)->Start();
  EXPECT_TRUE(absl::IsFailedPrecondition(port.status())) << port.status();
}

TEST_F(CoordinatorTest, JunkNamesForAnUnleasedRunCostHonestPendulumRunsNothing) {
  StartCoordinator();
  v1::SubmitSweepResponse resp;
  ASSERT_TRUE(Submit(R"({"name":"pendulum","studies":[{"experiment":"pendulum",
      "agents":[{"agent":"mlqc","set":{"modules":8}}],"seeds":1,"trials":3,
      "trace_trials":[2]}]})",
                     &resp)
                  .ok());
  // 65 messages of 64 new names each (more than the old process-wide 4096)
  // for a run nobody leased: each is rejected before it is decoded.
  const std::string attacker = Register();
  {
    v1::StreamMetricsResponse stream;
    auto ctx = Ctx();
    auto writer = worker_->StreamMetrics(ctx.get(), &stream);
    for (int i = 0; i < 65; ++i) {
      ASSERT_TRUE(writer->Write(JunkMessage(attacker, 999999, 1, 1, 64 * i, 64))) << i;
    }
    writer->WritesDone();
    const grpc::Status s = writer->Finish();
    ASSERT_TRUE(s.ok()) << s.error_message();
    EXPECT_EQ(stream.trials_accepted(), 0);
    ASSERT_EQ(stream.rejected_size(), 1);
    EXPECT_EQ(stream.rejected(0).run_id(), 999999);
  }
  // An honest worker then runs the pendulum sweep to the end.
  std::atomic<bool> stop{false}, exited{false};
  absl::Status worker_status;
  std::thread worker([&] {
    worker::FarmWorkerOptions o;
    o.threads = 1;
    o.token = kToken;
    o.stop = &stop;
    o.trials_per_message = 2;
    worker_status = worker::RunFarmWorker(channel_, o);
    exited = true;
  });
  for (int i = 0; i < 3000 && !exited && !coordinator_->Idle(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  stop = true;
  worker.join();
  EXPECT_TRUE(worker_status.ok()) << worker_status;
  ASSERT_EQ(Count(path_, "SELECT count(*) FROM runs WHERE status = 'done'"), 1);
  // Exactly what ExecuteRun produces, names included.
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open_v2(path_.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* stmt = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(db, "SELECT config FROM runs", -1, &stmt, nullptr), SQLITE_OK);
  ASSERT_EQ(sqlite3_step(stmt), SQLITE_ROW);
  absl::StatusOr<v1::RunSpec> spec =
      runner::FromJson(reinterpret_cast<const char*>(sqlite3_column_text(stmt, 0)));
  sqlite3_finalize(stmt);
  ASSERT_TRUE(spec.ok());
  absl::StatusOr<RunResult> want = runner::ExecuteRun(*spec);
  ASSERT_TRUE(want.ok());
  size_t module_values = 0;
  for (const TrialMetrics& t : want->trials) {
    for (const auto& m : t.module_scalars) module_values += m.size();
  }
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM module_metrics"),
            static_cast<int64_t>(module_values));
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM traces"), 1);
  ASSERT_EQ(sqlite3_prepare_v2(db,
                               "SELECT trial, module, name, value FROM module_metrics "
                               "ORDER BY trial, module, name",
                               -1, &stmt, nullptr),
            SQLITE_OK);
  int checked = 0;
  while (sqlite3_step(stmt) == SQLITE_ROW) {
    const TrialMetrics& t = want->trials.at(static_cast<size_t>(sqlite3_column_int(stmt, 0) - 1));
    const auto& module = t.module_scalars.at(static_cast<size_t>(sqlite3_column_int(stmt, 1)));
    const std::string name = reinterpret_cast<const char*>(sqlite3_column_text(stmt, 2));
    const double got = sqlite3_column_double(stmt, 3);
    EXPECT_EQ(std::bit_cast<uint64_t>(got), std::bit_cast<uint64_t>(FindValue(module, name)))
        << name;
    ++checked;
  }
  sqlite3_finalize(stmt);
  sqlite3_close(db);
  EXPECT_EQ(checked, static_cast<int>(module_values));
}

TEST_F(CoordinatorTest, RunOverItsNameCapIsRefusedAndOtherRunsAreUnaffected) {
  StartCoordinator();
  v1::SubmitSweepResponse resp;
  ASSERT_TRUE(Submit(R"({"name":"two","studies":[{"experiment":"hunting",
      "agents":[{"agent":"flat-q"}],"seeds":2,"trials":2}]})",
                     &resp)
                  .ok());
  const std::string w = Register();
  const std::vector<v1::Lease> leases = Lease(w, 2);
  ASSERT_EQ(leases.size(), 2u);
  const v1::Lease& greedy = leases[0];
  {  // trial 1 four times over with 64 new names each (256: the cap), then trial 2 with 64 more
    v1::StreamMetricsResponse stream;
    auto ctx = Ctx();
    auto writer = worker_->StreamMetrics(ctx.get(), &stream);
    const int cap = static_cast<int>(kMaxNamesPerRun);
    for (int first = 0; first < cap; first += 64) {
      writer->Write(JunkMessage(w, greedy.run_id(), greedy.epoch(), 1, first, 64));
    }
    writer->Write(JunkMessage(w, greedy.run_id(), greedy.epoch(), 2, cap, 64));
    writer->WritesDone();
    EXPECT_EQ(writer->Finish().error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  }
  // Nothing of the refused message was buffered: trial 2 is missing.
  v1::CompleteRunResponse done = Complete(w, greedy);
  ASSERT_EQ(done.acks_size(), 1);
  EXPECT_FALSE(done.acks(0).ok());
  EXPECT_NE(done.acks(0).error().find("1 were streamed"), std::string::npos)
      << done.acks(0).error();
  // The other run streams and commits as ever.
  v1::StreamMetricsResponse stream;
  ASSERT_TRUE(StreamRun(w, leases[1], &stream).ok());
  EXPECT_EQ(stream.trials_accepted(), 2);
  done = Complete(w, leases[1]);
  EXPECT_TRUE(done.acks(0).ok()) << done.acks(0).error();
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM runs WHERE status = 'done'"), 1);
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM trials"), 2);
}

// Issue 10 item 2 (snapshot-only messages to one leased run), scaled to a
// 1 MiB run budget, and item 8's steps = -7: refused, nothing written, and
// the run then commits its honest results.
TEST_F(CoordinatorTest, OverBudgetAndImpossibleMetricsAreRefusedAndTheRunStillCommits) {
  budgets_.max_run_bytes = 1 << 20;
  StartCoordinator();
  v1::SubmitSweepResponse resp;
  ASSERT_TRUE(Submit(R"({"name":"flood","studies":[{"experiment":"hunting",
      "agents":[{"agent":"flat-q"}],"seeds":2,"trials":5}]})",
                     &resp)
                  .ok());
  const std::string w = Register();
  const std::vector<v1::Lease> leases = Lease(w, 2);
  ASSERT_EQ(leases.size(), 2u);
  auto send = [&](const v1::MetricsBatch& msg) {
    v1::StreamMetricsResponse stream;
    auto ctx = Ctx();
    auto writer = worker_->StreamMetrics(ctx.get(), &stream);
    writer->Write(msg);
    writer->WritesDone();
    return writer->Finish();
  };
  const v1::Lease& run = leases[0];
  v1::MetricsBatch flood;
  flood.set_worker_id(w);
  v1::RunMetrics* m = flood.add_runs();
  m->set_run_id(run.run_id());
  m->set_epoch(run.epoch());
  for (int k = 0; k < 80; ++k) {  // 80 x 2 000 values: 1.3 MB
    v1::Snapshot* snap = m->add_snapshots();
    snap->set_trial(5);
    snap->set_module(0);
    snap->set_kind("value");
    snap->mutable_values()->Resize(2000, 0.5);
  }
  grpc::Status s = send(flood);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << s.error_message();
  EXPECT_NE(s.error_message().find("--max-run-bytes"), std::string::npos) << s.error_message();
  // Within the budget, still not a snapshot this run can take.
  m->mutable_snapshots()->DeleteSubrange(1, 79);
  s = send(flood);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << s.error_message();
  EXPECT_NE(s.error_message().find("2000 values"), std::string::npos) << s.error_message();
  // Steps = -7.
  v1::MetricsBatch bad = JunkMessage(w, run.run_id(), run.epoch(), 1, 0, 0);
  bad.mutable_runs(0)->mutable_scalars(0)->set_values(0, -7);
  s = send(bad);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << s.error_message();
  for (const std::string& word :
       {absl::StrCat("run ", run.run_id()), std::string("trial 1"), std::string("steps -7")}) {
    EXPECT_NE(s.error_message().find(word), std::string::npos) << s.error_message();
  }
  EXPECT_EQ(coordinator_->scheduler_for_test().BufferedBytesOf(run.run_id()), 0);
  // The honest results of both runs then stream and commit.
  for (const v1::Lease& l : leases) {
    v1::StreamMetricsResponse stream;
    s = StreamRun(w, l, &stream);
    ASSERT_TRUE(s.ok()) << s.error_message();
    EXPECT_EQ(stream.trials_accepted(), 5);
    const v1::CompleteRunResponse done = Complete(w, l);
    ASSERT_EQ(done.acks_size(), 1);
    EXPECT_TRUE(done.acks(0).ok()) << done.acks(0).error();
  }
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM runs WHERE status = 'done'"), 2);
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM trials"), 10);
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM snapshots"), 2);
  EXPECT_EQ(coordinator_->scheduler_for_test().WorkerBufferedBytes(w), 0);
}

TEST_F(CoordinatorTest, GreedyWorkerCannotLeaseTheWholeSweep) {
  StartCoordinator();
  v1::SubmitSweepResponse resp;
  ASSERT_TRUE(Submit(kSweep, &resp).ok());
  const std::string greedy = Register(/*threads=*/1);
  EXPECT_EQ(Lease(greedy, 1024).size(), 2u);  // 2 per registered thread
  v1::LeaseRunsRequest req;
  req.set_worker_id(greedy);
  req.set_max_runs(1024);
  v1::LeaseRunsResponse full;
  ASSERT_TRUE(worker_->LeaseRuns(Ctx().get(), req, &full).ok());
  EXPECT_EQ(full.leases_size(), 0);
  EXPECT_GT(full.retry_after_ms(), 0);
  EXPECT_EQ(Lease(Register(/*threads=*/1), 1024).size(), 2u);
  EXPECT_EQ(Count(path_, "SELECT count(*) FROM runs WHERE status = 'pending'"), 2);
}

TEST_F(CoordinatorTest, LeaseCapOptionsAreValidated) {
  for (const auto& [per_thread, per_worker] :
       std::vector<std::pair<int, int>>{{0, 256}, {2, 0}, {2, 4097}}) {
    CoordinatorOptions o;
    o.db_path = path_;
    o.scheduler.leases_per_thread = per_thread;
    o.scheduler.max_leases_per_worker = per_worker;
    EXPECT_TRUE(absl::IsInvalidArgument(Coordinator::Open(o, &clock_).status()))
        << per_thread << " " << per_worker;
  }
}

TEST_F(CoordinatorTest, BufferBudgetOptionsAreValidated) {
  for (const auto& [run, worker] : std::vector<std::pair<int64_t, int64_t>>{{0, 1}, {1, 0}}) {
    CoordinatorOptions o;
    o.db_path = path_;
    o.scheduler.max_run_bytes = run;
    o.scheduler.max_worker_bytes = worker;
    EXPECT_TRUE(absl::IsInvalidArgument(Coordinator::Open(o, &clock_).status()))
        << run << " " << worker;
  }
}

}  // namespace
}  // namespace mmrl::farm
