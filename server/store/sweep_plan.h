// The planner: a sweep's runs, their run ids in a store and which of them are
// still to do. `mmrl run-sweep`, the coordinator's SubmitSweep (so `mmrl
// submit` and `mmrl local`), the client's check of a sweep file and the
// benches plan through it:
//
//   v1::Sweep --SweepPlan::Expand (runner::ExpandSweep)--> runs (run key,
//     resolved RunSpec) and their PlannedRuns          [no store touched yet]
//   --RecordPlan: ResultsStore::EnsureSweep (the plan is durable first; a
//     resubmission writes nothing) --ListRuns--> the stored rows, joined to
//     the planned runs by run key --> RecordedPlan: ids, status, ToDo()
//
// Errors (the callers' messages and exit codes rest on them):
//   Expand: runner::ExpandSweep's INVALID_ARGUMENT, naming study and field.
//   RecordPlan: a sweep of this name stored with another spec grows when
//   the new spec only extends it (runner/sweep_growth.h: more seeds, grid
//   values, agents or studies) and every stored run is still planned: its
//   new runs are recorded as pending with the new spec, in one transaction
//   (RecordedPlan::added). Any other change is FAILED_PRECONDITION "sweep
//   'NAME' already exists in this database with a different specification:
//   <the field that changed> ...", and nothing is written; a bad plan (empty
//   or duplicate run key, bad seed or trials) is INVALID_ARGUMENT. A stored
//   run whose key the plan lacks is DATA_LOSS "stored run 'KEY' is not in
//   the sweep" unless that run is done.
//   DiffPlan: what RecordPlan would do, computed and written nowhere.
//
// Thread safety: a SweepPlan is an immutable value. RecordPlan uses the store
// on the calling thread, so the store's one-thread rule applies.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "mmrl/v1/sweep.pb.h"
#include "runner/sweep.h"
#include "server/store/results_store.h"

namespace mmrl::store {

// A sweep expanded into its runs, before any store is touched.
class SweepPlan {
 public:
  // Validates and expands `sweep` (runner::ExpandSweep: at most `max_runs`).
  // `before`, if given, is a plan of the sweep this one grows (run-sweep's
  // last batch): a run it has under the same key with an equal specification
  // takes its configuration JSON from it rather than printing it again
  // (protobuf's JSON printer, ~30 us a run, was most of a growth's planning).
  static absl::StatusOr<SweepPlan> Expand(const v1::Sweep& sweep,
                                          size_t max_runs = runner::kDefaultMaxRunsPerSweep,
                                          const SweepPlan* before = nullptr);

  const std::string& name() const { return name_; }
  // The sweep it was expanded from.
  const v1::Sweep& sweep() const { return sweep_; }
  // The canonical JSON of the sweep: what the store compares on resume.
  const std::string& spec_json() const { return spec_json_; }
  // The runs in expansion order (the sweep's longest runs first).
  const std::vector<runner::ExpandedRun>& runs() const { return runs_; }
  // planned()[i] is runs()[i] as the store records it.
  const std::vector<PlannedRun>& planned() const { return planned_; }

 private:
  SweepPlan() = default;
  std::string name_;
  v1::Sweep sweep_;
  std::string spec_json_;
  std::vector<runner::ExpandedRun> runs_;
  std::vector<PlannedRun> planned_;
};

// A plan as a store holds it.
struct RecordedPlan {
  // plan_index of a done run that the plan lacks (the sweep's expansion
  // changed since it ran): it has nothing left to run.
  static constexpr size_t kNotPlanned = static_cast<size_t>(-1);

  int64_t sweep_id = 0;
  size_t added = 0;                // runs this call added to a stored sweep that grew
  std::vector<RunRow> rows;        // every run of the sweep as stored, in run_id order
  std::vector<size_t> plan_index;  // rows[i] is planned run plan_index[i] (same run key)

  // Indexes into rows of the runs not 'done' (each has a plan_index), in
  // run_id order (for a sweep recorded by this planner: the plan's order),
  // each run once (a run is listed once per run key that names it).
  std::vector<size_t> ToDo() const;
};

// `sweep` as resubmitted to `store`: each adaptive study keeps the seeds the
// stored sweep of its name has planned (runner::WithPlannedSeeds), so that a
// resubmitted file neither re-plans nor drops a batch that was added. `sweep`
// itself if no such sweep is stored, or its spec does not parse (then
// RecordPlan refuses the difference).
absl::StatusOr<v1::Sweep> WithStoredPlannedSeeds(ResultsStore& store, const v1::Sweep& sweep);

// What recording a plan would change in a store (issue 11, `--dry-run`):
// computed from the stored sweep, writing nothing.
struct PlanDiff {
  // Runs the plan adds, grouped by study and arm (a run key without its
  // seed), in plan order.
  struct Added {
    std::string study;            // "studies[0] (hunting)"
    std::string arm;              // "hunting/mmrl/trials=5000"
    std::vector<uint64_t> seeds;  // ascending
  };
  bool stored = false;  // a sweep of this name is stored
  // Non-empty: RecordPlan would refuse the plan with this FAILED_PRECONDITION
  // message (the changed field named) and write nothing.
  std::string refused;
  int64_t kept_done = 0;   // stored runs kept that are done
  int64_t kept_other = 0;  // ... that are not (still to run: pending, failed, ...)
  std::vector<Added> added;
  // Of the added runs, those the store holds already (the same configuration
  // and seed: another sweep planned it, or `mmrl run` ran it), which the
  // sweep refers to instead of running them again: done, and not done.
  int64_t linked_done = 0, linked_other = 0;

  int64_t runs_added() const;
};

// The difference between `plan` and the stored sweep of its name: its spec
// (nullopt: no such sweep) and its runs as (run key, status). The same
// decisions as RecordPlan (a sweep grows only as runner/sweep_growth.h
// allows, and keeps every stored run), without a store. `stored_status`, if
// given, says the status of the stored run of a configuration (its resolved
// JSON), nullopt if there is none: it counts the added runs that are linked.
using StoredStatus = std::function<std::optional<std::string>(const std::string& config_json)>;
PlanDiff DiffPlan(const SweepPlan& plan, const std::optional<std::string>& stored_spec,
                  std::span<const std::pair<std::string, std::string>> stored_runs,
                  const StoredStatus& stored_status = nullptr);
// The difference as `mmrl submit --dry-run` prints it, one line per group of
// added runs ("  + studies[0] (hunting) hunting/mmrl/trials=5000: seeds
// 10-19 (10 runs)").
std::string FormatPlanDiff(const SweepPlan& plan, const PlanDiff& diff);

// Records sweep `name` with its canonical spec and planned runs
// (EnsureSweep), lists its runs and joins them to `runs` by run key.
absl::StatusOr<RecordedPlan> RecordPlan(ResultsStore& store, const std::string& name,
                                        const std::string& spec_json,
                                        std::span<const PlannedRun> runs);
// The same for an expanded sweep: rows[i] runs plan.runs()[plan_index[i]].
absl::StatusOr<RecordedPlan> RecordPlan(ResultsStore& store, const SweepPlan& plan);

}  // namespace mmrl::store
