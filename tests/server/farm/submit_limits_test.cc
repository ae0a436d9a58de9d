// What SubmitSweep may make the coordinator hold or compute (issue 10 item
// 4): submissions expanding at once (Admission, --max-concurrent-submits),
// runs per sweep (--max-runs-per-sweep), runs queued over all sweeps
// (--max-queued-runs) and JSON nesting. Each refusal has its code, names the
// flag and writes nothing; an in-process coordinator, read back through a
// separate sqlite3 connection.
#include <grpcpp/grpcpp.h>
#include <sqlite3.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"
#include "mmrl/v1/farm.grpc.pb.h"
#include "server/farm/admission.h"
#include "server/farm/clock.h"
#include "server/farm/coordinator.h"

namespace mmrl::farm {
namespace {

TEST(AdmissionTest, AdmitsUpToItsLimitThenRefusesWithoutWaiting) {
  Admission admission(2);
  Admission::Ticket a = admission.TryEnter();
  Admission::Ticket b = admission.TryEnter();
  EXPECT_TRUE(a);
  EXPECT_TRUE(b);
  EXPECT_FALSE(admission.TryEnter());
  EXPECT_EQ(admission.held(), 2);
  a.Release();
  EXPECT_EQ(admission.held(), 1);
  Admission::Ticket c = admission.TryEnter();
  EXPECT_TRUE(c);
  // A moved ticket holds its slot once; the empty one releases nothing.
  Admission::Ticket d = std::move(c);
  EXPECT_FALSE(c);  // NOLINT(bugprone-use-after-move): checked on purpose
  EXPECT_EQ(admission.held(), 2);
  { Admission::Ticket gone = std::move(d); }
  EXPECT_EQ(admission.held(), 1);
  b = Admission::Ticket();  // assigning releases the slot held
  EXPECT_EQ(admission.held(), 0);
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

// A sweep of `seeds` flat-Q runs.
std::string Sweep(const std::string& name, int seeds) {
  return absl::StrCat(
      R"({"name": ")", name,
      R"(", "studies": [{"experiment": "hunting", "agents": [{"agent": "flat-q"}],)",
      R"( "seeds": )", seeds, R"(, "trials": 5}]})");
}

class SubmitLimitsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::path(::testing::TempDir()) /
           ("mmrl_submit_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    path_ = (dir_ / "farm.db").string();
  }
  void TearDown() override {
    coordinator_.reset();
    std::filesystem::remove_all(dir_);
  }

  void Start(CoordinatorOptions o) {
    o.db_path = path_;
    o.listen = "";  // in-process only
    absl::StatusOr<std::unique_ptr<Coordinator>> c = Coordinator::Open(o, &clock_);
    ASSERT_TRUE(c.ok()) << c.status();
    coordinator_ = std::move(*c);
    ASSERT_TRUE(coordinator_->Start().ok());
    client_ = v1::FarmClient::NewStub(coordinator_->InProcessChannel());
  }

  grpc::Status Submit(const std::string& json, v1::SubmitSweepResponse* resp = nullptr) {
    v1::SubmitSweepRequest req;
    req.set_sweep_json(json);
    v1::SubmitSweepResponse ignored;
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
    return client_->SubmitSweep(&ctx, req, resp != nullptr ? resp : &ignored);
  }

  int64_t Sweeps() const { return Count(path_, "SELECT count(*) FROM sweeps"); }
  int64_t Runs() const { return Count(path_, "SELECT count(*) FROM runs"); }

  FakeClock clock_;
  std::filesystem::path dir_;
  std::string path_;
  std::unique_ptr<Coordinator> coordinator_;
  std::unique_ptr<v1::FarmClient::Stub> client_;
};

TEST_F(SubmitLimitsTest, SubmissionPastTheConcurrencyLimitIsRefusedAtOnceThenAdmitted) {
  CoordinatorOptions o;
  o.max_concurrent_submits = 1;
  Start(o);
  // Hold the one slot, as a submission in progress would.
  Admission::Ticket held = coordinator_->submit_admission_for_test().TryEnter();
  ASSERT_TRUE(held);
  const grpc::Status refused = Submit(Sweep("a", 3));
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_NE(refused.error_message().find("1 submission(s) in progress"), std::string::npos)
      << refused.error_message();
  EXPECT_NE(refused.error_message().find("--max-concurrent-submits"), std::string::npos);
  EXPECT_EQ(Sweeps(), 0);
  // The refused call gave back nothing it did not take: still one held.
  EXPECT_EQ(coordinator_->submit_admission_for_test().held(), 1);
  held.Release();
  v1::SubmitSweepResponse resp;
  ASSERT_TRUE(Submit(Sweep("a", 3), &resp).ok());
  EXPECT_EQ(resp.runs(), 3);
  EXPECT_EQ(coordinator_->submit_admission_for_test().held(), 0);  // released when done
  // Refused calls release their slot too (here a bad sweep).
  EXPECT_EQ(Submit("{").error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(coordinator_->submit_admission_for_test().held(), 0);
}

TEST_F(SubmitLimitsTest, SweepPastMaxRunsPerSweepIsInvalidArgumentAndWritesNothing) {
  CoordinatorOptions o;
  o.max_runs_per_sweep = 5;
  Start(o);
  const grpc::Status s = Submit(Sweep("six", 6));
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("expands to 6 runs; the limit is 5 (--max-runs-per-sweep"),
            std::string::npos)
      << s.error_message();
  EXPECT_EQ(Sweeps(), 0);
  EXPECT_EQ(Runs(), 0);
  EXPECT_TRUE(Submit(Sweep("five", 5)).ok());
  EXPECT_EQ(Runs(), 5);
}

TEST_F(SubmitLimitsTest, QueuedRunsPastTheLimitAreResourceExhaustedUntilTheQueueDrains) {
  CoordinatorOptions o;
  o.max_queued_runs = 10;
  Start(o);
  ASSERT_TRUE(Submit(Sweep("a", 6)).ok());
  const grpc::Status s = Submit(Sweep("b", 6));
  EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_NE(s.error_message().find("holds 6 pending or running runs; this sweep's 6"),
            std::string::npos)
      << s.error_message();
  EXPECT_NE(s.error_message().find("--max-queued-runs"), std::string::npos);
  EXPECT_EQ(Sweeps(), 1);
  EXPECT_EQ(Runs(), 6);
  // Resubmitting a held sweep adds nothing: accepted.
  v1::SubmitSweepResponse resp;
  ASSERT_TRUE(Submit(Sweep("a", 6), &resp).ok());
  EXPECT_FALSE(resp.created());
  // Exactly up to the limit is accepted.
  ASSERT_TRUE(Submit(Sweep("c", 4)).ok());
  EXPECT_EQ(Submit(Sweep("d", 1)).error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  // Cancelled runs are no longer queued: room again.
  v1::CancelSweepRequest cancel;
  cancel.set_name("a");
  v1::CancelSweepResponse cancelled;
  grpc::ClientContext ctx;
  ASSERT_TRUE(client_->CancelSweep(&ctx, cancel, &cancelled).ok());
  EXPECT_TRUE(Submit(Sweep("b", 6)).ok());
  EXPECT_EQ(Sweeps(), 3);
}

TEST_F(SubmitLimitsTest, DeeplyNestedJsonIsRefusedBeforeParsing) {
  Start(CoordinatorOptions());
  const std::string deep = absl::StrCat(R"({"name": "d", "studies": )", std::string(20000, '['),
                                        std::string(20000, ']'), "}");
  const grpc::Status s = Submit(deep);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("nested deeper than 32 at byte offset"), std::string::npos)
      << s.error_message();
  EXPECT_EQ(Sweeps(), 0);
}

// --max-json-depth: a real sweep (a grid: 8 deep) passes at the smallest limit,
// 9 levels do not.
TEST_F(SubmitLimitsTest, JsonDepthIsTheCoordinatorsOption) {
  CoordinatorOptions o;
  o.max_json_depth = runner::kMinJsonDepth;
  Start(o);
  const std::string grid =
      R"({"name": "g", "studies": [{"experiment": "hunting", "agents": [{"agent": "flat-q",
          "grid": [{"key": "eta", "values": [0.1, 0.2]}]}], "seeds": 1, "trials": 2}]})";
  EXPECT_TRUE(Submit(grid).ok());
  const std::string nine = R"({"name": "n", "studies": [{"experiment": "hunting", "agents":
      [{"agent": "flat-q", "grid": [{"key": "eta", "values": [[0.1]]}]}], "seeds": 1}]})";
  const grpc::Status s = Submit(nine);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("nested deeper than 8 at byte offset"), std::string::npos)
      << s.error_message();
  EXPECT_EQ(Sweeps(), 1);
}

TEST_F(SubmitLimitsTest, LimitOptionsAreValidated) {
  for (int which = 0; which < 8; ++which) {
    CoordinatorOptions o;
    o.db_path = path_;
    o.listen = "";
    switch (which) {
      case 0:
        o.max_runs_per_sweep = 0;
        break;
      case 1:
        o.max_runs_per_sweep = runner::kMaxRunsPerSweep + 1;
        break;
      case 2:
        o.max_queued_runs = 0;
        break;
      case 3:
        o.max_queued_runs = kMaxQueuedRunsCap + 1;
        break;
      case 4:
        o.max_concurrent_submits = 0;
        break;
      case 5:
        o.max_json_depth = runner::kMinJsonDepth - 1;
        break;
      case 6:
        o.max_json_depth = runner::kMaxJsonDepthCap + 1;
        break;
      default:
        o.max_concurrent_submits = kMaxConcurrentSubmitsCap + 1;
        break;
    }
    absl::StatusOr<std::unique_ptr<Coordinator>> c = Coordinator::Open(o, &clock_);
    EXPECT_TRUE(absl::IsInvalidArgument(c.status())) << which;
  }
  EXPECT_FALSE(std::filesystem::exists(path_));
}

}  // namespace
}  // namespace mmrl::farm
