#include "server/store/sweep_plan.h"

#include <algorithm>
#include <map>
#include <string_view>
#include <unordered_map>
#include <unordered_set>
#include <utility>

#include "absl/strings/str_cat.h"
#include "base/status_macros.h"
#include "google/protobuf/util/message_differencer.h"
#include "runner/config.h"
#include "runner/sweep_growth.h"

namespace mmrl::store {

absl::StatusOr<SweepPlan> SweepPlan::Expand(const v1::Sweep& sweep, size_t max_runs,
                                            const SweepPlan* before) {
  MMRL_ASSIGN_OR_RETURN(std::vector<runner::ExpandedRun> runs,
                        runner::ExpandSweep(sweep, max_runs));
  SweepPlan plan;
  plan.name_ = sweep.name();
  plan.sweep_ = sweep;
  plan.spec_json_ = runner::CanonicalSweepJson(sweep);
  std::unordered_map<std::string_view, size_t> known;  // run key -> index in `before`
  if (before != nullptr && before->name_ == sweep.name()) {
    for (size_t i = 0; i < before->runs_.size(); ++i) known.emplace(before->runs_[i].run_key, i);
  }
  plan.planned_.reserve(runs.size());
  for (const runner::ExpandedRun& r : runs) {
    std::string config_json;
    auto it = known.find(r.run_key);
    if (it != known.end() && google::protobuf::util::MessageDifferencer::Equals(
                                 before->runs_[it->second].spec, r.spec)) {
      config_json = before->planned_[it->second].config_json;
    } else {
      config_json = runner::ToJson(r.spec);
    }
    plan.planned_.push_back({r.run_key, r.spec.experiment(), r.spec.agent(), r.spec.seed(),
                             r.spec.trials(), std::move(config_json)});
  }
  plan.runs_ = std::move(runs);
  return plan;
}

std::vector<size_t> RecordedPlan::ToDo() const {
  std::vector<size_t> to_do;
  for (size_t i = 0; i < rows.size(); ++i) {
    // A run the sweep planned under two keys (two arms of one configuration)
    // is one run, listed twice in a row (rows are in run_id order): run once.
    if (i > 0 && rows[i].run_id == rows[i - 1].run_id) continue;
    if (rows[i].status != "done") to_do.push_back(i);
  }
  return to_do;
}

namespace {

// FAILED_PRECONDITION naming what changed, as RecordPlan refuses a changed sweep.
absl::Status Refusal(const std::string& name, const std::string& why) {
  return absl::FailedPreconditionError(absl::StrCat(
      "sweep '", name, "' already exists in this database with a different specification: ", why,
      "; a sweep grows only by more seeds, grid values, agents or studies: use a new name or "
      "a new database"));
}

// "" if a stored sweep of spec `stored_spec` and runs `stored_keys` may grow
// into `spec_json` with runs `planned_keys`; otherwise why not.
std::string GrowthProblem(const std::string& stored_spec, const std::string& spec_json,
                          const std::unordered_set<std::string_view>& planned_keys,
                          std::span<const std::string_view> stored_keys) {
  absl::StatusOr<v1::Sweep> before = runner::ParseSweepJson(stored_spec);
  absl::StatusOr<v1::Sweep> now = runner::ParseSweepJson(spec_json);
  if (!before.ok() || !now.ok()) return "the stored specification does not parse";
  if (std::string why = runner::SweepGrowthError(*before, *now); !why.empty()) return why;
  for (std::string_view key : stored_keys) {
    if (!planned_keys.count(key)) {
      return absl::StrCat("its run '", std::string(key), "' is no longer planned");
    }
  }
  return "";
}

// A stored sweep whose spec differs from `spec_json`: grows it when the new
// spec only extends it and keeps every stored run; returns the runs added.
absl::StatusOr<size_t> Grow(ResultsStore& store, const std::string& name, int64_t sweep_id,
                            const std::string& stored_spec, const std::string& spec_json,
                            std::span<const PlannedRun> runs) {
  MMRL_ASSIGN_OR_RETURN(const std::vector<RunRow> rows, store.ListRuns(sweep_id));
  std::unordered_set<std::string_view> planned, stored;
  for (const PlannedRun& run : runs) planned.insert(run.run_key);
  std::vector<std::string_view> stored_keys;
  for (const RunRow& row : rows) stored_keys.push_back(row.plan.run_key);
  if (std::string why = GrowthProblem(stored_spec, spec_json, planned, stored_keys); !why.empty()) {
    return Refusal(name, why);
  }
  stored.insert(stored_keys.begin(), stored_keys.end());
  std::vector<PlannedRun> added;
  for (const PlannedRun& run : runs) {
    if (!stored.count(run.run_key)) added.push_back(run);
  }
  MMRL_RETURN_IF_ERROR(store.GrowSweep(sweep_id, stored_spec, spec_json, added));
  return added.size();
}

// Seeds as ranges: "0-9, 12, 14-15".
std::string SeedRanges(const std::vector<uint64_t>& seeds) {
  std::string text;
  for (size_t i = 0; i < seeds.size();) {
    size_t j = i;
    while (j + 1 < seeds.size() && seeds[j + 1] == seeds[j] + 1) ++j;
    absl::StrAppend(&text, text.empty() ? "" : ", ", seeds[i]);
    if (j > i) absl::StrAppend(&text, "-", seeds[j]);
    i = j + 1;
  }
  return text;
}

}  // namespace

absl::StatusOr<RecordedPlan> RecordPlan(ResultsStore& store, const std::string& name,
                                        const std::string& spec_json,
                                        std::span<const PlannedRun> runs) {
  RecordedPlan recorded;
  MMRL_ASSIGN_OR_RETURN(const auto stored, store.FindSweep(name));
  if (stored && stored->second != spec_json) {
    MMRL_ASSIGN_OR_RETURN(recorded.added,
                          Grow(store, name, stored->first, stored->second, spec_json, runs));
  }
  MMRL_ASSIGN_OR_RETURN(recorded.sweep_id, store.EnsureSweep(name, spec_json, runs));
  MMRL_ASSIGN_OR_RETURN(recorded.rows, store.ListRuns(recorded.sweep_id));
  // The stored rows are in run_id order, which is the order the plan was
  // first recorded in: row i is almost always planned run i. Only where that
  // fails is the join by run key done through a map.
  const std::vector<RunRow>& rows = recorded.rows;
  recorded.plan_index.reserve(rows.size());
  bool by_position = true;
  std::unordered_map<std::string_view, size_t> by_key;
  for (size_t i = 0; i < rows.size(); ++i) {
    const std::string& key = rows[i].plan.run_key;
    if (by_position && i < runs.size() && runs[i].run_key == key) {
      recorded.plan_index.push_back(i);
      continue;
    }
    if (by_position) {
      by_position = false;
      by_key.reserve(runs.size());
      for (size_t k = 0; k < runs.size(); ++k) by_key.emplace(runs[k].run_key, k);
    }
    auto it = by_key.find(key);
    if (it != by_key.end()) {
      recorded.plan_index.push_back(it->second);
    } else if (rows[i].status == "done") {
      recorded.plan_index.push_back(RecordedPlan::kNotPlanned);  // nothing left to run
    } else {
      return absl::DataLossError(absl::StrCat("stored run '", key, "' is not in the sweep"));
    }
  }
  return recorded;
}

absl::StatusOr<v1::Sweep> WithStoredPlannedSeeds(ResultsStore& store, const v1::Sweep& sweep) {
  MMRL_ASSIGN_OR_RETURN(const auto stored, store.FindSweep(sweep.name()));
  if (!stored) return sweep;
  absl::StatusOr<v1::Sweep> was = runner::ParseSweepJson(stored->second);
  if (!was.ok()) return sweep;
  return runner::WithPlannedSeeds(*was, sweep);
}

int64_t PlanDiff::runs_added() const {
  int64_t n = 0;
  for (const Added& a : added) n += static_cast<int64_t>(a.seeds.size());
  return n;
}

PlanDiff DiffPlan(const SweepPlan& plan, const std::optional<std::string>& stored_spec,
                  std::span<const std::pair<std::string, std::string>> stored_runs,
                  const StoredStatus& stored_status) {
  PlanDiff diff;
  diff.stored = stored_spec.has_value();
  std::unordered_set<std::string_view> planned, stored;
  for (const PlannedRun& run : plan.planned()) planned.insert(run.run_key);
  std::vector<std::string_view> stored_keys;
  for (const auto& [key, status] : stored_runs) {
    stored_keys.push_back(key);
    (status == "done" ? diff.kept_done : diff.kept_other) += 1;
  }
  if (diff.stored && *stored_spec != plan.spec_json()) {
    if (std::string why = GrowthProblem(*stored_spec, plan.spec_json(), planned, stored_keys);
        !why.empty()) {
      diff.refused = std::string(Refusal(plan.name(), why).message());
      return diff;
    }
  }
  stored.insert(stored_keys.begin(), stored_keys.end());
  // Each run's study: the sweep's studies expanded one at a time (claims
  // dropped: a claim may select runs of several studies).
  std::unordered_map<std::string, std::string> study_of;
  absl::StatusOr<v1::Sweep> sweep = runner::ParseSweepJson(plan.spec_json());
  for (int i = 0; sweep.ok() && i < sweep->studies_size(); ++i) {
    v1::Sweep one = *sweep;
    one.clear_claims();
    one.clear_studies();
    *one.add_studies() = sweep->studies(i);
    absl::StatusOr<std::vector<runner::ExpandedRun>> runs = runner::ExpandSweep(one);
    if (!runs.ok()) continue;
    for (const runner::ExpandedRun& r : *runs) {
      study_of.emplace(r.run_key,
                       absl::StrCat("studies[", i, "] (", sweep->studies(i).experiment(), ")"));
    }
  }
  std::map<std::pair<std::string, std::string>, size_t> group;  // (study, arm) -> index in added
  for (const PlannedRun& run : plan.planned()) {
    if (stored.count(run.run_key)) continue;
    if (stored_status) {
      if (const std::optional<std::string> status = stored_status(run.config_json)) {
        (*status == "done" ? diff.linked_done : diff.linked_other) += 1;
      }
    }
    std::string arm = run.run_key;
    if (const size_t slash = arm.rfind("/seed="); slash != std::string::npos) arm.resize(slash);
    auto it = study_of.find(run.run_key);
    std::string study = it != study_of.end() ? it->second : "studies[?]";
    auto [g, inserted] = group.try_emplace({study, arm}, diff.added.size());
    if (inserted) diff.added.push_back({std::move(study), std::move(arm), {}});
    diff.added[g->second].seeds.push_back(run.seed);
  }
  for (PlanDiff::Added& a : diff.added) std::sort(a.seeds.begin(), a.seeds.end());
  return diff;
}

std::string FormatPlanDiff(const SweepPlan& plan, const PlanDiff& diff) {
  std::string text;
  if (!diff.refused.empty()) {
    return absl::StrCat("sweep ", plan.name(), ": refused: ", diff.refused, "\n");
  }
  const int64_t kept = diff.kept_done + diff.kept_other;
  const int64_t added = diff.runs_added();
  if (!diff.stored) {
    absl::StrAppend(&text, "sweep ", plan.name(), ": new, ", added, " run(s) to add\n");
  } else if (added == 0) {
    absl::StrAppend(&text, "sweep ", plan.name(), ": unchanged, nothing to add; ", kept,
                    " stored run(s) kept (", diff.kept_done, " done, ", diff.kept_other,
                    " not done)\n");
  } else {
    absl::StrAppend(&text, "sweep ", plan.name(), ": grows by ", added, " run(s); ", kept,
                    " stored run(s) kept (", diff.kept_done, " done, ", diff.kept_other,
                    " not done)\n");
  }
  if (diff.linked_done + diff.linked_other > 0) {
    absl::StrAppend(&text, "  of the runs to add, ", diff.linked_done,
                    " are stored and done already and ", diff.linked_other,
                    " stored and still to run (the same configuration and seed, planned by "
                    "another sweep or run by `mmrl run`): referred to, not run again\n");
  }
  for (const PlanDiff::Added& a : diff.added) {
    absl::StrAppend(&text, "  + ", a.study, " ", a.arm, ": seed", a.seeds.size() == 1 ? " " : "s ",
                    SeedRanges(a.seeds), " (", a.seeds.size(), " run",
                    a.seeds.size() == 1 ? "" : "s", ")\n");
  }
  return text;
}

absl::StatusOr<RecordedPlan> RecordPlan(ResultsStore& store, const SweepPlan& plan) {
  return RecordPlan(store, plan.name(), plan.spec_json(), plan.planned());
}

}  // namespace mmrl::store
