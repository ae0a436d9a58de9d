// runner/recording.h: a study's recording of module rows. A run computes the
// same trials under every mode; only the module rows it keeps differ, and its
// final window's reduction, stored whatever the mode, gives Section 4.1's
// specialisation bit for bit as the rows did. Bad recordings are refused at
// parse with the field named; the rules refuse rows a run should not carry;
// the store writes and reads the reduction (module_windows).
#include "runner/recording.h"

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "absl/strings/str_cat.h"

#include "claims/run_checks.h"
#include "core/hunting/specialisation.h"
#include "runner/config.h"
#include "runner/execute.h"
#include "runner/metrics_rules.h"
#include "runner/registry.h"
#include "runner/sweep.h"
#include "server/store/results_reader.h"
#include "server/store/results_store.h"

namespace mmrl::runner {
namespace {

v1::RunSpec MmrlSpec(int trials, v1::Recording::ModuleRows mode, int every = 0) {
  absl::StatusOr<v1::RunSpec> spec = NewRunSpec("hunting", "mmrl");
  EXPECT_TRUE(spec.ok()) << spec.status();
  spec->set_trials(trials);
  spec->set_seed(3);
  spec->mutable_recording()->set_module_trials(mode);
  spec->mutable_recording()->set_every(every);
  const absl::Status s = Resolve(&*spec);
  EXPECT_TRUE(s.ok()) << s;
  return *spec;
}

void ExpectRefused(const absl::Status& s, const std::vector<std::string>& parts) {
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << s;
  for (const std::string& p : parts) {
    EXPECT_NE(s.message().find(p), std::string::npos) << "'" << p << "' not in: " << s.message();
  }
}

TEST(RecordingTest, BadRecordingsAreRefusedNamingTheField) {
  v1::Recording r;
  EXPECT_TRUE(ValidateRecording(r, "recording").ok());
  r.set_module_trials(static_cast<v1::Recording::ModuleRows>(7));
  ExpectRefused(ValidateRecording(r, "studies[1].recording"),
                {"studies[1].recording.module_trials", "unknown mode 7", "ALL, EVERY and NONE"});
  r.set_module_trials(v1::Recording::EVERY);
  ExpectRefused(ValidateRecording(r, "recording"), {"recording.every", ">= 1", "got 0"});
  r.set_every(-3);
  ExpectRefused(ValidateRecording(r, "recording"), {"recording.every", "got -3"});
  r.set_every(10);
  EXPECT_TRUE(ValidateRecording(r, "recording").ok());
  r.set_module_trials(v1::Recording::NONE);
  ExpectRefused(ValidateRecording(r, "recording"), {"recording.every", "only with", "NONE"});
}

TEST(RecordingTest, ASweepWithABadRecordingIsRefusedAtParse) {
  const std::string head =
      R"({"name": "r", "studies": [{"experiment": "hunting", "agents": [{"agent": "mmrl"}], )"
      R"("seeds": 1, "trials": 10, "recording": )";
  auto expand = [&](const std::string& recording) -> absl::Status {
    absl::StatusOr<v1::Sweep> sweep = ParseSweepJson(head + recording + "}]}");
    if (!sweep.ok()) return sweep.status();
    return ExpandSweep(*sweep).status();
  };
  ExpectRefused(expand(R"({"module_trials": "EVERY", "every": 0})"),
                {"studies[0].recording.every"});
  ExpectRefused(expand(R"({"module_trials": "EVERY", "every": -5})"),
                {"studies[0].recording.every", "got -5"});
  ExpectRefused(expand(R"({"module_trials": 9})"), {"studies[0].recording.module_trials"});
  const absl::Status unknown = expand(R"({"module_trials": "SOMETIMES"})");
  EXPECT_FALSE(unknown.ok());
  EXPECT_NE(unknown.message().find("module_trials"), std::string::npos) << unknown;
  ExpectRefused(expand(R"({"modul_trials": "NONE"})"), {"modul_trials"});
  // A good one reaches the run's configuration; the default is not spelled out.
  absl::StatusOr<v1::Sweep> sweep = ParseSweepJson(head + R"({"module_trials": "NONE"}}]})");
  ASSERT_TRUE(sweep.ok()) << sweep.status();
  absl::StatusOr<std::vector<ExpandedRun>> runs = ExpandSweep(*sweep);
  ASSERT_TRUE(runs.ok()) << runs.status();
  EXPECT_EQ(runs->front().spec.recording().module_trials(), v1::Recording::NONE);
  sweep = ParseSweepJson(head + R"({"module_trials": "ALL"}}]})");
  ASSERT_TRUE(sweep.ok());
  runs = ExpandSweep(*sweep);
  ASSERT_TRUE(runs.ok());
  EXPECT_FALSE(runs->front().spec.has_recording());
}

TEST(RecordingTest, AClaimOnModuleRowsAStudyDoesNotKeepIsRefusedAtPlanning) {
  auto expand = [](const std::string& recording, const std::string& statistic) {
    const std::string json =
        R"({"name": "r", "studies": [{"experiment": "hunting", "agents": [{"agent": "mmrl"}], )"
        R"("seeds": 2, "trials": 10)" +
        recording + R"(}], "claims": [{"name": "c", "statistic": )" + statistic +
        R"(, "arm_a": {"agent": "mmrl"}, "relation": "AT_LEAST", "threshold": 0.5}]})";
    absl::StatusOr<v1::Sweep> sweep = ParseSweepJson(json);
    EXPECT_TRUE(sweep.ok()) << sweep.status();
    return ExpandSweep(*sweep).status();
  };
  const std::string likelihood =
      R"({"kind": "MODULE_METRIC", "metric": "likelihood", "lo": 0, "hi": 1})";
  EXPECT_TRUE(expand("", likelihood).ok()) << expand("", likelihood);
  ExpectRefused(expand(R"(, "recording": {"module_trials": "NONE"})", likelihood),
                {"claims[0].statistic.metric", "'likelihood'", "studies[0].recording",
                 "module_trials NONE", "module_trials ALL"});
  ExpectRefused(expand(R"(, "recording": {"module_trials": "EVERY", "every": 5})", likelihood),
                {"claims[0].statistic.metric", "module_trials EVERY 5"});
  // The specialisation check reads the reduction every run keeps.
  const std::string check = R"({"kind": "CHECK", "check": "hunting-specialised"})";
  EXPECT_TRUE(expand(R"(, "recording": {"module_trials": "NONE"})", check).ok());
}

v1::RunSpec MlqcSpec(const std::vector<std::string>& kept) {
  absl::StatusOr<v1::RunSpec> spec = NewRunSpec("pendulum", "mlqc");
  EXPECT_TRUE(spec.ok()) << spec.status();
  spec->set_trials(3);
  spec->set_seed(2);
  EXPECT_TRUE(ApplyOverride(&*spec, "env.trial_time", "2").ok());
  for (const std::string& name : kept) spec->mutable_recording()->add_module_metrics(name);
  const absl::Status s = Resolve(&*spec);
  EXPECT_TRUE(s.ok()) << s;
  return *spec;
}

TEST(RecordingTest, ModuleMetricsKeepOnlyTheNamesGivenAndTheRestOfTheRun) {
  v1::Recording bad;
  bad.add_module_metrics("a21");
  bad.add_module_metrics("a 21");
  ExpectRefused(ValidateRecording(bad, "studies[2].recording"),
                {"studies[2].recording.module_metrics[1]", "'a 21'", "not a metric name"});
  bad.set_module_metrics(1, "a21");
  ExpectRefused(ValidateRecording(bad, "recording"),
                {"recording.module_metrics[1]", "given twice"});

  absl::StatusOr<RunResult> all = ExecuteRun(MlqcSpec({}));
  const v1::RunSpec spec = MlqcSpec({"b", "a21"});
  absl::StatusOr<RunResult> kept = ExecuteRun(spec);
  ASSERT_TRUE(all.ok() && kept.ok());
  absl::StatusOr<MetricsRules> rules = MetricsRulesOf(spec);
  ASSERT_TRUE(rules.ok());
  ASSERT_EQ(all->trials.size(), kept->trials.size());
  for (size_t k = 0; k < all->trials.size(); ++k) {
    const TrialMetrics& a = all->trials[k];
    const TrialMetrics& b = kept->trials[k];
    EXPECT_EQ(a.reward, b.reward);
    EXPECT_EQ(a.responsibility, b.responsibility);
    ASSERT_EQ(a.module_scalars.size(), b.module_scalars.size());
    ASSERT_FALSE(b.module_scalars.empty());
    for (size_t m = 0; m < a.module_scalars.size(); ++m) {
      ASSERT_GT(a.module_scalars[m].size(), 2u);
      ASSERT_EQ(b.module_scalars[m].size(), 2u);  // in the run's order: a21 before b
      EXPECT_STREQ(b.module_scalars[m][0].name, "a21");
      EXPECT_STREQ(b.module_scalars[m][1].name, "b");
      EXPECT_EQ(b.module_scalars[m][0].value, FindValue(a.module_scalars[m], "a21"));
      EXPECT_EQ(b.module_scalars[m][1].value, FindValue(a.module_scalars[m], "b"));
    }
    EXPECT_TRUE(CheckTrial(*rules, b).ok()) << CheckTrial(*rules, b);
    ExpectRefused(CheckTrial(*rules, a),
                  {"module metric", "does not keep", "module_metrics b, a21"});
  }

  // Planning: the names must be the runs' own, and a claim must read what is kept.
  auto expand = [](const std::string& experiment, const std::string& agent,
                   const std::string& names, const std::string& claims) {
    const std::string json = R"({"name": "r", "studies": [{"experiment": ")" + experiment +
                             R"(", "agents": [{"agent": ")" + agent +
                             R"("}], "set": {"trial_time": 2}, "seeds": 1, "trials": 3, )"
                             R"("recording": {"module_metrics": )" +
                             names + "}}]" + claims + "}";
    absl::StatusOr<v1::Sweep> sweep = ParseSweepJson(json);
    EXPECT_TRUE(sweep.ok()) << sweep.status();
    return ExpandSweep(*sweep).status();
  };
  EXPECT_TRUE(expand("pendulum", "mlqc", R"(["a21", "b"])", "").ok());
  ExpectRefused(expand("pendulum", "mlqc", R"(["a21", "a12"])", ""),
                {"studies[0].recording.module_metrics[1]", "'a12'", "they report a21"});
  ExpectRefused(expand("pendulum", "actor-critic", R"(["a21"])", ""),
                {"studies[0].recording.module_metrics[0]", "report none"});
  const std::string claim = R"(, "claims": [{"name": "c", "statistic": {"kind": "MODULE_METRIC",
      "metric": "@NAME@", "lo": -100, "hi": 100}, "arm_a": {"agent": "mlqc"},
      "relation": "AT_LEAST", "threshold": 0})";
  auto with = [&](const std::string& metric) {
    std::string c = claim;
    c.replace(c.find("@NAME@"), 6, metric);
    return c + "]";
  };
  EXPECT_TRUE(expand("pendulum", "mlqc", R"(["a21"])", with("a21")).ok());
  ExpectRefused(expand("pendulum", "mlqc", R"(["a21"])", with("k")),
                {"claims[0].statistic.metric", "'k'", "module_metrics (a21)", "add it there"});
}

TEST(RecordingTest, EveryModeComputesTheSameRunAndKeepsWhatItSays) {
  const int T = 60;
  absl::StatusOr<RunResult> all = ExecuteRun(MmrlSpec(T, v1::Recording::ALL));
  absl::StatusOr<RunResult> none = ExecuteRun(MmrlSpec(T, v1::Recording::NONE));
  absl::StatusOr<RunResult> every = ExecuteRun(MmrlSpec(T, v1::Recording::EVERY, 25));
  ASSERT_TRUE(all.ok() && none.ok() && every.ok());
  for (const RunResult* r : {&*none, &*every}) {
    ASSERT_EQ(r->trials.size(), all->trials.size());
    for (size_t k = 0; k < all->trials.size(); ++k) {
      const TrialMetrics& a = all->trials[k];
      const TrialMetrics& b = r->trials[k];
      EXPECT_EQ(a.steps, b.steps);
      EXPECT_EQ(a.reward, b.reward);
      EXPECT_EQ(a.condition, b.condition);
      const bool kept = r == &*every && (k + 1) % 25 == 0;
      EXPECT_EQ(b.responsibility.empty(), !kept) << "trial " << k + 1;
      if (kept) {
        EXPECT_EQ(a.responsibility, b.responsibility);
        EXPECT_EQ(a.likelihood, b.likelihood);
      }
      EXPECT_EQ(a.window_first, b.window_first);
      EXPECT_EQ(a.window_trials, b.window_trials);
      EXPECT_EQ(a.window_responsibility, b.window_responsibility);
      EXPECT_EQ(a.window_likelihood, b.window_likelihood);
    }
    EXPECT_EQ(r->snapshots.size(), all->snapshots.size());
  }
  // The reduction sits on the last trial: the final fifth, 4 prey kinds.
  const TrialMetrics& last = all->trials.back();
  EXPECT_EQ(last.window_first, T - T / 5 + 1);
  ASSERT_EQ(last.window_trials.size(), 4u);
  ASSERT_EQ(last.window_likelihood.size(), 4u * last.responsibility.size());
  double counted = 0;
  for (double n : last.window_trials) counted += n;
  EXPECT_GT(counted, 0);
  EXPECT_LE(counted, T / 5);
  for (size_t k = 0; k + 1 < all->trials.size(); ++k) {
    EXPECT_EQ(all->trials[k].window_first, 0);
    EXPECT_TRUE(all->trials[k].window_likelihood.empty());
  }
}

TEST(RecordingTest, TheReductionGivesTheSpecialisationOfTheRowsBitForBit) {
  const int T = 400;
  absl::StatusOr<RunResult> all = ExecuteRun(MmrlSpec(T, v1::Recording::ALL));
  ASSERT_TRUE(all.ok());
  const int first = FinalWindowFirst(T);
  const hunting::Specialisation rows = hunting::MeasureSpecialisation(all->trials, first, T);
  ASSERT_EQ(rows.modules, 4);
  const TrialMetrics& last = all->trials.back();
  std::vector<std::array<double, hunting::kNumPreyKinds>> matrix(4);
  for (int i = 0; i < 4; ++i) {
    for (int p = 0; p < 4; ++p) matrix[i][p] = last.window_likelihood[i * 4 + p];
  }
  const hunting::Specialisation reduced = hunting::SpecialisationOf(matrix);
  EXPECT_EQ(reduced.likelihood, rows.likelihood);  // bit for bit
  EXPECT_EQ(reduced.kind_of_module, rows.kind_of_module);
  EXPECT_EQ(reduced.one_to_one, rows.one_to_one);
  EXPECT_EQ(reduced.min_own_likelihood, rows.min_own_likelihood);
}

TEST(RecordingTest, TheRulesRefuseRowsTheRunDoesNotKeep) {
  const v1::RunSpec spec = MmrlSpec(40, v1::Recording::NONE);
  absl::StatusOr<MetricsRules> rules = MetricsRulesOf(spec);
  ASSERT_TRUE(rules.ok());
  absl::StatusOr<RunResult> run = ExecuteRun(spec);
  ASSERT_TRUE(run.ok());
  for (const TrialMetrics& t : run->trials) {
    EXPECT_TRUE(CheckTrial(*rules, t).ok()) << CheckTrial(*rules, t);
  }
  TrialMetrics t = run->trials[4];
  t.responsibility = {0.25, 0.25, 0.25, 0.25};
  ExpectRefused(CheckTrial(*rules, t), {"trial 5", "module rows", "module_trials NONE"});
  t = run->trials[4];
  t.window_first = 33;
  ExpectRefused(CheckTrial(*rules, t), {"trial 5", "module window", "last trial (40)"});
  TrialMetrics last = run->trials.back();
  last.window_first = 1;
  ExpectRefused(CheckTrial(*rules, last), {"trial 40", "from trial 1", "starts at 33"});
  last = run->trials.back();
  last.window_trials[0] = 9;  // the window has 8 trials
  ExpectRefused(CheckTrial(*rules, last), {"window_trials counts", "the window has 8"});
  last = run->trials.back();
  last.window_trials[1] = 0.5;
  ExpectRefused(CheckTrial(*rules, last), {"not a count"});
  last = run->trials.back();
  last.window_likelihood[3] = 1.5;
  ExpectRefused(CheckTrial(*rules, last), {"window_likelihood[3] = 1.5"});
  last = run->trials.back();
  last.window_first = 0;
  last.window_trials.clear();
  ExpectRefused(CheckTrial(*rules, last), {"trial 40", "final window starts at 33"});
}

class RecordingStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("mmrl_recording_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
            "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
};

TEST_F(RecordingStoreTest, AStoreKeepsTheReductionWhateverTheRecording) {
  const std::string path = (dir_ / "r.db").string();
  const int T = 200;
  std::vector<int64_t> ids;
  std::vector<RunResult> results;
  {
    absl::StatusOr<std::unique_ptr<store::ResultsStore>> s = store::ResultsStore::Open(path);
    ASSERT_TRUE(s.ok()) << s.status();
    for (auto mode : {v1::Recording::ALL, v1::Recording::NONE}) {
      const v1::RunSpec spec = MmrlSpec(T, mode);
      absl::StatusOr<RunResult> r = ExecuteRun(spec);
      ASSERT_TRUE(r.ok());
      store::PlannedRun plan;
      plan.run_key = mode == v1::Recording::ALL ? "all" : "none";
      plan.experiment = "hunting";
      plan.agent = "mmrl";
      plan.seed = 3;
      plan.trials = T;
      plan.config_json = absl::StrCat("{\"recording\": ", static_cast<int>(mode), "}");
      absl::StatusOr<int64_t> id = (*s)->InsertCompletedRun(plan, *r);
      ASSERT_TRUE(id.ok()) << id.status();
      ids.push_back(*id);
      results.push_back(*std::move(r));
    }
  }
  absl::StatusOr<std::unique_ptr<store::ResultsReader>> reader = store::ResultsReader::Open(path);
  ASSERT_TRUE(reader.ok());
  ASSERT_TRUE((*reader)->layout().has_module_windows);
  int rows_all = 0, rows_none = 0;
  ASSERT_TRUE((*reader)
                  ->ForEachModuleTrial(ids[0], 1, [&](const store::ModuleTrialRow&) { ++rows_all; })
                  .ok());
  ASSERT_TRUE(
      (*reader)
          ->ForEachModuleTrial(ids[1], 1, [&](const store::ModuleTrialRow&) { ++rows_none; })
          .ok());
  EXPECT_EQ(rows_all, 4 * T);
  EXPECT_EQ(rows_none, 0);
  const hunting::Specialisation want =
      hunting::MeasureSpecialisation(results[0].trials, FinalWindowFirst(T), T);
  for (int64_t id : ids) {
    absl::StatusOr<std::vector<store::ModuleWindowRow>> w = (*reader)->ModuleWindows(id);
    ASSERT_TRUE(w.ok());
    EXPECT_EQ(w->size(), 16u);  // 4 modules x 4 prey kinds
    std::optional<hunting::Specialisation> got =
        claims::SpecialisationFromWindows(*w, FinalWindowFirst(T), T);
    ASSERT_TRUE(got.has_value());
    EXPECT_EQ(got->likelihood, want.likelihood);
    EXPECT_EQ(got->kind_of_module, want.kind_of_module);
    EXPECT_EQ(got->min_own_likelihood, want.min_own_likelihood);
    // Another window is not this one.
    EXPECT_FALSE(claims::SpecialisationFromWindows(*w, 1, T).has_value());
  }
}

}  // namespace
}  // namespace mmrl::runner
