// What the pendulum sections (Figures 4-8: sections/fig4.cc, fig5_6.cc,
// fig7.cc, fig8.cc) share: whether the store holds pendulum runs, window
// means over a run's trials, the MLQC module models of a snapshot (with R_i
// from the run's configuration; layout and Figure 5 band in
// checks/mlqc_model.h), and the section-line charts of the learned models
// that Figures 5, 6 and 8 draw.
#pragma once

#include <optional>
#include <span>
#include <string>
#include <vector>

#include "checks/mlqc_model.h"
#include "dashboard/page.h"
#include "dashboard/report_data.h"
#include "dashboard/stats.h"

namespace mmrl::dashboard {

inline constexpr char kNoPendulumText[] = "<b>not run</b>: this database holds no pendulum runs.";
inline constexpr char kNoUprightText[] =
    "pendulum runs exist, but the store has no upright_time column";

// True if any group is not a hunting group.
bool HasPendulum(const ReportData& data);
// True if no run of the group switches conditions (switch_trial 0).
bool Stationary(const ReportData& data, const Group& g);

// The mean of per-seed fractions (retention, share of trials swung up) with
// its Student-t interval clipped to [0, 1], where a fraction lives.
MeanInterval FractionInterval(std::span<const double> fractions);
// Mean over trials first..last (1-based) on `condition` (-1: any) of the
// average reward reward / (steps dt), or with `success` the fraction swung up
// (checks::SuccessFraction); NaN if none.
double WindowMean(const RunInfo& run, const RunAggregate& agg, int first, int last, int condition,
                  bool success);

// One module's model from a 'model' snapshot of `run`, R_i from its resolved
// configuration (checks::ControlCost).
using checks::IsBottomModule;
using checks::IsTopModule;
using checks::ModuleModel;
std::optional<ModuleModel> ParseModuleModel(const SnapshotArray& a, const RunInfo& run);

// One faceted chart per group (the section lines at each snapshot trial of
// its first run): the prediction models, and with `reward` the reward models.
// Returns the number of charts drawn.
int RenderSections(const ReportData& data, const std::vector<int>& groups, bool reward, Page* page);

// Yardsticks (issue 13): the groups that face the same task as group
// `reference` (Group::env_key) with an agent of `agents`, one per (agent,
// modules): the reference's sweep first, then the most runs.
std::vector<int> SameTaskGroups(const ReportData& data, int reference,
                                const std::vector<std::string>& agents);
// A table of what each group reaches over the last fifth of its trials, per
// pendulum (condition) of the first group's task, beside that task's optimum
// (core/pendulum/optimum.h): average reward, share of the trial upright,
// trials swung up, the score (avg - (-1)) / (optimum avg - (-1)) [A] (0:
// hanging at rest, r = -1 per s; 1: the optimum), and with a switch schedule
// the handover delay and false switches. Nothing for no group.
void RenderYardsticks(const ReportData& data, const std::vector<int>& groups, Page* page);

}  // namespace mmrl::dashboard
