// A study's trials recorded as epochs (config.proto Recording.trials EPOCHS):
// refused at parse and at planning where the epochs cannot give what the
// report and the claims read exactly; reduced on the compute thread
// (runner/recording.h), each epoch's sums those of its trials; stored as
// trial_epochs rows instead of trials rows (server/store); carried by the
// farm's wire and checked by the coordinator's rules (server/farm/codec.h,
// runner/metrics_rules.h, the Scheduler); and the claims' statistics of such
// a run are those of the same run with every trial row, bit for bit.
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "claims/evaluate.h"
#include "runner/config.h"
#include "runner/execute.h"
#include "runner/metrics_rules.h"
#include "runner/recording.h"
#include "runner/registry.h"
#include "runner/sweep.h"
#include "server/farm/clock.h"
#include "server/farm/codec.h"
#include "server/farm/scheduler.h"
#include "server/store/results_reader.h"
#include "server/store/results_store.h"

namespace mmrl::runner {
namespace {

void ExpectRefused(const absl::Status& s, const std::vector<std::string>& parts) {
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << s;
  for (const std::string& p : parts) {
    EXPECT_NE(s.message().find(p), std::string::npos) << "'" << p << "' not in: " << s.message();
  }
}

v1::Recording Epochs(int k) {
  v1::Recording r;
  r.set_trials(v1::Recording::EPOCHS);
  r.set_epoch(k);
  r.set_module_trials(v1::Recording::NONE);
  return r;
}

v1::RunSpec HuntingSpec(const std::string& agent, int trials, const v1::Recording& recording,
                        uint64_t seed = 3) {
  absl::StatusOr<v1::RunSpec> spec = NewRunSpec("hunting", agent);
  EXPECT_TRUE(spec.ok()) << spec.status();
  spec->set_trials(trials);
  spec->set_seed(seed);
  *spec->mutable_recording() = recording;
  const absl::Status s = Resolve(&*spec);
  EXPECT_TRUE(s.ok()) << s;
  return *spec;
}

TEST(TrialEpochsTest, BadRecordingsAreRefusedNamingTheField) {
  v1::Recording r = Epochs(200);
  EXPECT_TRUE(ValidateRecording(r, "recording").ok());
  r.set_epoch(0);
  ExpectRefused(ValidateRecording(r, "studies[2].recording"),
                {"studies[2].recording.epoch", ">= 1 with trials EPOCHS", "got 0"});
  r.set_epoch(-4);
  ExpectRefused(ValidateRecording(r, "recording"), {"recording.epoch", "got -4"});
  r = v1::Recording();
  r.set_epoch(200);
  ExpectRefused(ValidateRecording(r, "recording"), {"recording.epoch", "only with trials EPOCHS"});
  r = Epochs(200);
  r.set_module_trials(v1::Recording::ALL);
  ExpectRefused(ValidateRecording(r, "recording"),
                {"recording.module_trials", "must be NONE with trials EPOCHS"});
  r = v1::Recording();
  r.set_trials(v1::Recording::NONE);
  ExpectRefused(ValidateRecording(r, "recording"),
                {"recording.trials", "unknown mode NONE", "ALL and EPOCHS"});
  r = v1::Recording();
  r.set_module_trials(v1::Recording::EPOCHS);
  ExpectRefused(ValidateRecording(r, "recording"),
                {"recording.module_trials", "EPOCHS is a mode of recording.trials"});
}

absl::Status ExpandJson(const std::string& json) {
  absl::StatusOr<v1::Sweep> sweep = ParseSweepJson(json);
  if (!sweep.ok()) return sweep.status();
  return ExpandSweep(*sweep).status();
}

std::string Study(const std::string& experiment, const std::string& agent, int trials,
                  const std::string& recording, const std::string& extra = "") {
  return absl::StrCat(R"({"experiment": ")", experiment, R"(", "agents": [{"agent": ")", agent,
                      R"("}], "seeds": 2, "trials": )", trials, R"(, "recording": )", recording,
                      extra, "}");
}

TEST(TrialEpochsTest, AStudyWhoseEpochsTheReportCannotReadIsRefusedAtParse) {
  const std::string epochs = R"({"trials": "EPOCHS", "epoch": 200, "module_trials": "NONE"})";
  auto sweep = [](const std::string& study) {
    return ExpandJson(absl::StrCat(R"({"name": "e", "studies": [)", study, "]}"));
  };
  EXPECT_TRUE(sweep(Study("hunting", "mmrl", 1000, epochs)).ok());
  ExpectRefused(sweep(Study("hunting", "mmrl", 1000,
                            R"({"trials": "EPOCHS", "epoch": 0, "module_trials": "NONE"})")),
                {"studies[0].recording.epoch"});
  ExpectRefused(sweep(Study("hunting", "mmrl", 1000, R"({"trials": "EPOCHS", "epoch": 200})")),
                {"studies[0].recording.module_trials", "NONE"});
  const absl::Status unknown = sweep(Study("hunting", "mmrl", 1000, R"({"trials": "SOME"})"));
  EXPECT_FALSE(unknown.ok());
  EXPECT_NE(unknown.message().find("trials"), std::string::npos) << unknown;
  // The report's 200-trial curve epochs and the final window must be whole epochs.
  ExpectRefused(sweep(Study("hunting", "mmrl", 1000,
                            R"({"trials": "EPOCHS", "epoch": 300, "module_trials": "NONE"})")),
                {"studies[0].recording.epoch", "200-trial epochs", "300 does not divide"});
  ExpectRefused(sweep(Study("hunting", "mmrl", 1100, epochs)),
                {"studies[0].recording.epoch", "final window (trials 881..1100", "divides 880"});
  ExpectRefused(sweep(Study("pendulum", "mlqc", 100,
                            R"({"trials": "EPOCHS", "epoch": 10, "module_trials": "NONE"})")),
                {"studies[0].recording.trials", "hunting studies", "trials ALL"});
  ExpectRefused(sweep(Study("hunting", "mmrl", 1000, epochs, R"(, "trace_trials": [3])")),
                {"studies[0].trace_trials", "trials ALL"});
  // A run's epochs travel in one message: at most 100 000 rows (4 prey kinds an epoch).
  const std::string ones = R"({"trials": "EPOCHS", "epoch": 1, "module_trials": "NONE"})";
  EXPECT_TRUE(sweep(Study("hunting", "mmrl", 25000, ones)).ok());
  ExpectRefused(sweep(Study("hunting", "mmrl", 25005, ones)),
                {"studies[0].recording.epoch", "up to 100020 epoch rows", "over the 100000"});
}

TEST(TrialEpochsTest, TheTrialRecordingIsNamedForEveryAgent) {
  const std::string json = absl::StrCat(
      R"({"name": "e", "studies": [{"experiment": "hunting", "agents": [{"agent": "flat-q"}, )",
      R"({"agent": "mmrl"}], "seeds": 1, "trials": 500, "recording": )",
      R"({"trials": "EPOCHS", "epoch": 100, "module_trials": "NONE"}}]})");
  absl::StatusOr<v1::Sweep> sweep = ParseSweepJson(json);
  ASSERT_TRUE(sweep.ok()) << sweep.status();
  absl::StatusOr<std::vector<ExpandedRun>> runs = ExpandSweep(*sweep);
  ASSERT_TRUE(runs.ok()) << runs.status();
  ASSERT_EQ(runs->size(), 2u);
  for (const ExpandedRun& run : *runs) {
    EXPECT_EQ(run.spec.recording().trials(), v1::Recording::EPOCHS) << run.run_key;
    EXPECT_EQ(run.spec.recording().epoch(), 100) << run.run_key;
    EXPECT_EQ(run.spec.recording().module_trials(), v1::Recording::NONE) << run.run_key;
  }
}

TEST(TrialEpochsTest, AClaimTheEpochsCannotGiveExactlyIsRefusedAtPlanning) {
  auto expand = [](const std::string& statistic, const std::string& relation = "AT_MOST",
                   double threshold = 10) {
    return ExpandJson(
        absl::StrCat(R"({"name": "e", "studies": [)",
                     Study("hunting", "mmrl", 1000,
                           R"({"trials": "EPOCHS", "epoch": 100, "module_trials": "NONE"})"),
                     R"(], "claims": [{"name": "c", "statistic": )", statistic,
                     R"(, "arm_a": {"agent": "mmrl"}, "relation": ")", relation,
                     R"(", "threshold": )", threshold, "}]}"));
  };

  EXPECT_TRUE(expand(R"({"kind": "FINAL"})").ok()) << expand(R"({"kind": "FINAL"})");
  EXPECT_TRUE(expand(R"({"kind": "TRIAL_METRIC", "metric": "steps", "first_trial": 201, )"
                     R"("last_trial": 400})")
                  .ok());
  ExpectRefused(expand(R"({"kind": "TRIAL_METRIC", "metric": "steps", "first_trial": 201, )"
                       R"("last_trial": 450})"),
                {"claims[0].statistic", "claim 'c'", "trials 201..450",
                 "studies[0].recording (trials EPOCHS, epoch 100)", "trials ALL",
                 "an epoch that divides the window"});
  ExpectRefused(expand(R"({"kind": "TRIAL_METRIC", "metric": "sigma", "lo": 0, "hi": 1})"),
                {"claims[0].statistic.metric", "'sigma'", "does not keep"});
  ExpectRefused(expand(R"({"kind": "CHECK", "check": "fig3-value"})", "AT_LEAST", 0.8),
                {"claims[0].statistic.check", "'fig3-value'", "per-trial rows"});
  ExpectRefused(expand(R"({"kind": "MODULE_METRIC", "metric": "likelihood", "lo": 0, "hi": 1})"),
                {"claims[0].statistic", "module metric"});
  const std::string check = R"({"kind": "CHECK", "check": "hunting-specialised"})";
  EXPECT_TRUE(expand(check, "AT_LEAST", 0.8).ok()) << expand(check, "AT_LEAST", 0.8);
}

TEST(TrialEpochsTest, EachEpochSumsItsTrialsAndTheLastOneMayBeShort) {
  const v1::RunSpec spec = HuntingSpec("mmrl", 450, v1::Recording());
  absl::StatusOr<RunResult> all = ExecuteRun(spec);
  ASSERT_TRUE(all.ok()) << all.status();
  const std::vector<TrialEpoch> epochs = ReduceToEpochs(all->trials, 200);
  ASSERT_FALSE(epochs.empty());
  EXPECT_EQ(epochs.front().first_trial, 1);
  EXPECT_EQ(epochs.back().first_trial, 401);
  EXPECT_EQ(epochs.back().last_trial, 450);  // the short last epoch
  for (const TrialEpoch& e : epochs) {
    int64_t n = 0, steps = 0, terminated = 0;
    double reward = 0;
    for (int t = e.first_trial; t <= e.last_trial; ++t) {
      const TrialMetrics& m = all->trials[static_cast<size_t>(t - 1)];
      if (m.condition != e.condition) continue;
      ++n;
      steps += m.steps;
      reward += m.reward;
      terminated += m.terminated ? 1 : 0;
    }
    EXPECT_EQ(e.trials, n);
    EXPECT_EQ(e.steps, steps);
    EXPECT_EQ(e.reward, reward);
    EXPECT_EQ(e.reward_trials, n);
    EXPECT_EQ(e.terminated, terminated);
  }
}

TEST(TrialEpochsTest, ARunRecordedAsEpochsCarriesItsLastTrialAndTheSameWindow) {
  const v1::RunSpec spec_all = HuntingSpec("mmrl", 400, v1::Recording());
  const v1::RunSpec spec_epochs = HuntingSpec("mmrl", 400, Epochs(200));
  absl::StatusOr<RunResult> all = ExecuteRun(spec_all);
  absl::StatusOr<RunResult> epochs = ExecuteRun(spec_epochs);
  ASSERT_TRUE(all.ok() && epochs.ok());
  EXPECT_TRUE(all->epochs.empty());
  ASSERT_EQ(epochs->trials.size(), 1u);
  const TrialMetrics& carrier = epochs->trials.front();
  EXPECT_EQ(carrier.trial, 400);
  EXPECT_TRUE(carrier.responsibility.empty());
  EXPECT_EQ(carrier.window_first, all->trials.back().window_first);
  EXPECT_EQ(carrier.window_likelihood, all->trials.back().window_likelihood);  // bit for bit
  EXPECT_EQ(carrier.window_trials, all->trials.back().window_trials);
  const std::vector<TrialEpoch> want = ReduceToEpochs(all->trials, 200);
  ASSERT_EQ(epochs->epochs.size(), want.size());
  for (size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(epochs->epochs[i].steps, want[i].steps);
    EXPECT_EQ(epochs->epochs[i].condition, want[i].condition);
  }
  // The coordinator's rules take the carrier and the epochs, and refuse others.
  absl::StatusOr<MetricsRules> rules = MetricsRulesOf(spec_epochs);
  ASSERT_TRUE(rules.ok());
  EXPECT_TRUE(CheckTrial(*rules, carrier).ok()) << CheckTrial(*rules, carrier);
  EXPECT_TRUE(CheckEpochs(*rules, epochs->epochs).ok()) << CheckEpochs(*rules, epochs->epochs);
  std::vector<TrialEpoch> bad = epochs->epochs;
  bad.front().trials += 1;
  ExpectRefused(CheckEpochs(*rules, bad), {"epoch 1..200"});
  bad = epochs->epochs;
  bad.pop_back();
  ExpectRefused(CheckEpochs(*rules, bad), {"epoch 201..400", "counts"});
  bad = epochs->epochs;
  bad.front().steps = -1;
  ExpectRefused(CheckEpochs(*rules, bad), {"steps -1 outside"});
  bad = epochs->epochs;
  bad.front().last_trial = 100;
  ExpectRefused(CheckEpochs(*rules, bad), {"ends at 100, not 200"});
  bad = epochs->epochs;
  std::swap(bad[0], bad[1]);
  ExpectRefused(CheckEpochs(*rules, bad), {"conditions must ascend"});
  bad = epochs->epochs;
  bad.resize(bad.size() / 2);
  ExpectRefused(CheckEpochs(*rules, bad), {"cover trials 1..200 of the run's 400"});
  absl::StatusOr<MetricsRules> all_rules = MetricsRulesOf(spec_all);
  ASSERT_TRUE(all_rules.ok());
  ExpectRefused(CheckEpochs(*all_rules, epochs->epochs), {"keeps its trials rows"});
}

TEST(TrialEpochsTest, TheWireCarriesEpochsBitForBitAndRefusesMalformedOnes) {
  const v1::RunSpec spec = HuntingSpec("cql", 450, Epochs(200));
  absl::StatusOr<RunResult> r = ExecuteRun(spec);
  ASSERT_TRUE(r.ok());
  v1::RunMetrics m;
  farm::EncodeTrials(r->trials, &m);
  farm::EncodeEpochs(r->epochs, &m);
  std::vector<TrialEpoch> decoded;
  ASSERT_TRUE(farm::DecodeEpochs(m, &decoded).ok());
  ASSERT_EQ(decoded.size(), r->epochs.size());
  for (size_t i = 0; i < decoded.size(); ++i) {
    EXPECT_EQ(decoded[i].first_trial, r->epochs[i].first_trial);
    EXPECT_EQ(decoded[i].last_trial, r->epochs[i].last_trial);
    EXPECT_EQ(decoded[i].condition, r->epochs[i].condition);
    EXPECT_EQ(decoded[i].steps, r->epochs[i].steps);
    EXPECT_EQ(decoded[i].reward, r->epochs[i].reward);
    EXPECT_EQ(decoded[i].terminated, r->epochs[i].terminated);
  }
  EXPECT_EQ(farm::BufferedBytes(m), farm::BufferedBytes(r->trials, {}, decoded));
  v1::RunMetrics bad = m;
  bad.mutable_epochs()->RemoveLast();
  decoded.clear();
  ExpectRefused(farm::DecodeEpochs(bad, &decoded), {"epoch columns"});
  EXPECT_TRUE(decoded.empty());
  bad = m;
  bad.mutable_epochs(3)->set_values(0, 2.5);  // trials
  ExpectRefused(farm::DecodeEpochs(bad, &decoded), {"epoch 0", "trials 2.5", "not an integer"});
  bad = m;
  bad.mutable_epochs(4)->add_values(1);  // steps: one more than the others
  ExpectRefused(farm::DecodeEpochs(bad, &decoded), {"epoch column 'steps'"});
  bad = m;
  bad.set_num_trials(0);
  ExpectRefused(farm::DecodeEpochs(bad, &decoded), {"with the run's last trial"});
}

TEST(TrialEpochsTest, TheSchedulerTakesEpochsWithTheLastTrialOnly) {
  farm::FakeClock clock;
  farm::Scheduler scheduler(&clock, {/*lease_ms=*/1000, /*max_attempts=*/3});
  const v1::RunSpec spec = HuntingSpec("flat-q", 400, Epochs(200), 1);
  std::vector<store::RunRow> rows(1);
  rows[0].run_id = 1;
  rows[0].plan.run_key = "k1";
  rows[0].plan.trials = 400;
  rows[0].status = "pending";
  scheduler.AddSweep({7, "s", "{}"}, rows, {spec});
  const std::string w = scheduler.RegisterWorker("a", 1);
  const farm::LeaseGrant g = scheduler.Lease(w, 1).at(0);
  absl::StatusOr<RunResult> run = ExecuteRun(spec);
  ASSERT_TRUE(run.ok());
  // Trial rows of a run recorded as epochs, or its trial without its epochs: refused.
  std::vector<TrialMetrics> first(1);
  first[0].trial = 1;
  ExpectRefused(scheduler.AppendMetrics(w, 1, g.epoch, first, {}), {"recorded as epochs"});
  ExpectRefused(scheduler.AppendMetrics(w, 1, g.epoch, run->trials, {}), {"recorded as epochs"});
  std::vector<farm::Scheduler::MetricsAppend> batch(1);
  batch[0].run_id = 1;
  batch[0].epoch = g.epoch;
  batch[0].trials = run->trials;
  batch[0].epochs = run->epochs;
  batch[0].epochs.back().trials += 1;
  ExpectRefused(scheduler.AppendBatch(w, batch), {"run 1", "epoch 201..400"});
  EXPECT_TRUE(absl::IsFailedPrecondition(scheduler.BeginCommit(w, 1, g.epoch).status()));
  batch[0].trials = run->trials;
  batch[0].epochs = run->epochs;
  ASSERT_TRUE(scheduler.AppendBatch(w, batch).ok());
  absl::StatusOr<RunResult> r = scheduler.BeginCommit(w, 1, g.epoch);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->trials.size(), 1u);
  EXPECT_EQ(r->epochs.size(), run->epochs.size());
  // A run that keeps its trials takes no epochs.
  farm::Scheduler other(&clock, {1000, 3});
  const v1::RunSpec all = HuntingSpec("flat-q", 4, v1::Recording(), 1);
  rows[0].plan.trials = 4;
  other.AddSweep({7, "s", "{}"}, rows, {all});
  const std::string w2 = other.RegisterWorker("b", 1);
  const farm::LeaseGrant g2 = other.Lease(w2, 1).at(0);
  batch[0].epoch = g2.epoch;
  batch[0].trials = {};
  batch[0].epochs = run->epochs;  // (the scheduler took the ones above)
  ExpectRefused(other.AppendBatch(w2, batch), {"keeps its trials rows"});
  EXPECT_TRUE(batch[0].lease.ok()) << batch[0].lease;
}

class TrialEpochsStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ =
        std::filesystem::temp_directory_path() /
        ("mmrl_trial_epochs_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
         "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
};

TEST_F(TrialEpochsStoreTest, TheStoreKeepsEpochsAndTheClaimsReadTheSameStatistics) {
  const std::string path = (dir_ / "e.db").string();
  const int T = 1000;
  const v1::RunSpec spec_all = HuntingSpec("mmrl", T, v1::Recording());
  const v1::RunSpec spec_epochs = HuntingSpec("mmrl", T, Epochs(200));
  absl::StatusOr<RunResult> all = ExecuteRun(spec_all);
  absl::StatusOr<RunResult> epochs = ExecuteRun(spec_epochs);
  ASSERT_TRUE(all.ok() && epochs.ok());
  int64_t id_all = 0, id_epochs = 0;
  {
    absl::StatusOr<std::unique_ptr<store::ResultsStore>> s = store::ResultsStore::Open(path);
    ASSERT_TRUE(s.ok()) << s.status();
    store::PlannedRun plan;
    plan.experiment = "hunting";
    plan.agent = "mmrl";
    plan.seed = 3;
    plan.trials = T;
    plan.run_key = "all";
    plan.config_json = "{\"all\": 1}";
    absl::StatusOr<int64_t> a = (*s)->InsertCompletedRun(plan, *all);
    ASSERT_TRUE(a.ok()) << a.status();
    id_all = *a;
    // A malformed result is refused and writes nothing.
    plan.run_key = "epochs";
    plan.config_json = "{\"epochs\": 1}";
    RunResult bad = *epochs;
    bad.epochs.pop_back();
    EXPECT_FALSE((*s)->InsertCompletedRun(plan, bad).ok());
    bad = *epochs;
    bad.trials.push_back(bad.trials.front());
    ExpectRefused((*s)->InsertCompletedRun(plan, bad).status(), {"carries its last trial"});
    absl::StatusOr<int64_t> e = (*s)->InsertCompletedRun(plan, *epochs);
    ASSERT_TRUE(e.ok()) << e.status();
    id_epochs = *e;
  }
  absl::StatusOr<std::unique_ptr<store::ResultsReader>> reader = store::ResultsReader::Open(path);
  ASSERT_TRUE(reader.ok());
  ASSERT_TRUE((*reader)->layout().has_trial_epochs);
  int trial_rows = 0;
  ASSERT_TRUE(
      (*reader)->ForEachTrial(id_epochs, [&](const store::TrialRow&) { ++trial_rows; }).ok());
  EXPECT_EQ(trial_rows, 0);
  absl::StatusOr<std::vector<store::TrialEpochRow>> rows = (*reader)->TrialEpochs(id_epochs);
  ASSERT_TRUE(rows.ok());
  EXPECT_EQ(rows->size(), epochs->epochs.size());
  absl::StatusOr<std::vector<store::TrialEpochRow>> none = (*reader)->TrialEpochs(id_all);
  ASSERT_TRUE(none.ok());
  EXPECT_TRUE(none->empty());
  absl::StatusOr<std::vector<store::ModuleWindowRow>> windows = (*reader)->ModuleWindows(id_epochs);
  ASSERT_TRUE(windows.ok());
  EXPECT_EQ(windows->size(), 16u);

  // The run summaries (the run_summary view's statistics; the reader takes a
  // run recorded as epochs from its epochs): the same numbers.
  std::map<int64_t, store::RunSummaryRow> summaries;
  ASSERT_TRUE(
      (*reader)
          ->ForEachRunSummary({}, [&](const store::RunSummaryRow& r) { summaries[r.run_id] = r; })
          .ok());
  ASSERT_EQ(summaries.size(), 2u);
  ASSERT_TRUE(summaries[id_all].final.has_value());
  EXPECT_EQ(summaries[id_epochs].final, summaries[id_all].final);
  EXPECT_EQ(summaries[id_epochs].trials_to_criterion, summaries[id_all].trials_to_criterion);
  EXPECT_EQ(summaries[id_epochs].success, summaries[id_all].success);

  // The claims' statistics from the trials and from the epochs, each read as
  // the claims read a run (claims::ReadRunTrials): the same bits.
  store::DoneRunRow row_all, row_epochs;
  row_all.run_id = id_all;
  row_epochs.run_id = id_epochs;
  for (store::DoneRunRow* r : {&row_all, &row_epochs}) {
    r->experiment = "hunting";
    r->trials = T;
  }
  std::vector<v1::Statistic> statistics(4);
  statistics[0].set_kind(v1::Statistic::FINAL);
  statistics[1].set_kind(v1::Statistic::TRIALS_TO_CRITERION);
  statistics[2].set_kind(v1::Statistic::TRIAL_METRIC);
  statistics[2].set_metric("steps");
  statistics[2].set_first_trial(201);
  statistics[2].set_last_trial(400);
  statistics[3].set_kind(v1::Statistic::TRIAL_METRIC);
  statistics[3].set_metric("reward");
  for (const v1::Statistic& s : statistics) {
    absl::StatusOr<claims::RunTrials> from_trials =
        claims::ReadRunTrials(**reader, row_all, spec_all, s);
    absl::StatusOr<claims::RunTrials> from_epochs =
        claims::ReadRunTrials(**reader, row_epochs, spec_epochs, s);
    ASSERT_TRUE(from_trials.ok() && from_epochs.ok()) << s.ShortDebugString();
    EXPECT_TRUE(from_trials->epochs.empty());
    EXPECT_EQ(from_epochs->epochs.size(), 5u);
    const double a = claims::RunStatistic(s, *from_trials);
    const double b = claims::RunStatistic(s, *from_epochs);
    EXPECT_FALSE(std::isnan(a)) << s.ShortDebugString();
    EXPECT_EQ(a, b) << s.ShortDebugString();
  }
  // Epochs that stop short of the run's trials are data loss, not a statistic.
  row_epochs.trials = T + 200;
  EXPECT_TRUE(absl::IsDataLoss(
      claims::ReadRunTrials(**reader, row_epochs, spec_epochs, statistics[0]).status()));
}

}  // namespace
}  // namespace mmrl::runner
