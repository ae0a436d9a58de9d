#include "server/store/sweep_plan.h"

#include <string_view>
#include <unordered_map>
#include <unordered_set>
#include <utility>

#include "absl/strings/str_cat.h"
#include "base/status_macros.h"
#include "runner/config.h"
#include "runner/sweep_growth.h"

namespace mmrl::store {

absl::StatusOr<SweepPlan> SweepPlan::Expand(const v1::Sweep& sweep, size_t max_runs) {
  MMRL_ASSIGN_OR_RETURN(std::vector<runner::ExpandedRun> runs,
                        runner::ExpandSweep(sweep, max_runs));
  SweepPlan plan;
  plan.name_ = sweep.name();
  plan.sweep_ = sweep;
  plan.spec_json_ = runner::CanonicalSweepJson(sweep);
  plan.planned_.reserve(runs.size());
  for (const runner::ExpandedRun& r : runs) {
    plan.planned_.push_back({r.run_key, r.spec.experiment(), r.spec.agent(), r.spec.seed(),
                             r.spec.trials(), runner::ToJson(r.spec)});
  }
  plan.runs_ = std::move(runs);
  return plan;
}

std::vector<size_t> RecordedPlan::ToDo() const {
  std::vector<size_t> to_do;
  for (size_t i = 0; i < rows.size(); ++i) {
    if (rows[i].status != "done") to_do.push_back(i);
  }
  return to_do;
}

namespace {

// A stored sweep whose spec differs from `spec_json`: grows it when the new
// spec only extends it and keeps every stored run; returns the runs added.
absl::StatusOr<size_t> Grow(ResultsStore& store, const std::string& name, int64_t sweep_id,
                            const std::string& stored_spec, const std::string& spec_json,
                            std::span<const PlannedRun> runs) {
  const auto refuse = [&](const std::string& why) {
    return absl::FailedPreconditionError(absl::StrCat(
        "sweep '", name, "' already exists in this database with a different specification: ", why,
        "; a sweep grows only by more seeds, grid values, agents or studies: use a new name or "
        "a new database"));
  };
  absl::StatusOr<v1::Sweep> before = runner::ParseSweepJson(stored_spec);
  absl::StatusOr<v1::Sweep> now = runner::ParseSweepJson(spec_json);
  if (!before.ok() || !now.ok()) return refuse("the stored specification does not parse");
  if (std::string why = runner::SweepGrowthError(*before, *now); !why.empty()) return refuse(why);
  MMRL_ASSIGN_OR_RETURN(const std::vector<RunRow> rows, store.ListRuns(sweep_id));
  std::unordered_set<std::string_view> planned, stored;
  for (const PlannedRun& run : runs) planned.insert(run.run_key);
  for (const RunRow& row : rows) {
    if (!planned.count(row.plan.run_key)) {
      return refuse(absl::StrCat("its run '", row.plan.run_key, "' is no longer planned"));
    }
    stored.insert(row.plan.run_key);
  }
  std::vector<PlannedRun> added;
  for (const PlannedRun& run : runs) {
    if (!stored.count(run.run_key)) added.push_back(run);
  }
  MMRL_RETURN_IF_ERROR(store.GrowSweep(sweep_id, stored_spec, spec_json, added));
  return added.size();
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

absl::StatusOr<RecordedPlan> RecordPlan(ResultsStore& store, const SweepPlan& plan) {
  return RecordPlan(store, plan.name(), plan.spec_json(), plan.planned());
}

}  // namespace mmrl::store
