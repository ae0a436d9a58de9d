#include "dashboard/report_data.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <map>
#include <set>
#include <string_view>
#include <thread>
#include <tuple>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "base/status_macros.h"
#include "checks/spec8.h"
#include "claims/run_checks.h"
#include "core/run.h"
#include "runner/config.h"
#include "runner/config_diff.h"
#include "server/store/results_reader.h"

namespace mmrl::dashboard {
namespace {

using store::ResultsReader;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
// Connections that read the runs' trials in parallel (the machines have 2 cores).
constexpr int kReadThreads = 2;

// The k=v segments of a run key after "experiment/agent/", without trials and seed.
std::vector<std::pair<std::string, std::string>> ParamsOfKey(const std::string& key) {
  std::vector<std::pair<std::string, std::string>> params;
  size_t start = 0;
  int segment = 0;
  while (start <= key.size()) {
    size_t end = key.find('/', start);
    if (end == std::string::npos) end = key.size();
    const std::string part = key.substr(start, end - start);
    if (segment >= 2) {
      const size_t eq = part.find('=');
      if (eq != std::string::npos && eq > 0) {
        std::string k = part.substr(0, eq);
        if (k != "trials" && k != "seed") params.emplace_back(std::move(k), part.substr(eq + 1));
      }
    }
    ++segment;
    start = end + 1;
  }
  return params;
}

// A number as written in a run key ("0.10000000000000001") in short form.
std::string ShortValue(const std::string& text) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0') return text;
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}

std::string LabelOf(const std::vector<std::pair<std::string, std::string>>& params, int trials) {
  std::string label;
  for (const auto& [k, v] : params) absl::StrAppend(&label, k, "=", ShortValue(v), " ");
  if (label.empty()) label = "default ";
  absl::StrAppend(&label, "trials=", trials);
  return label;
}

// A run's configuration from its stored resolved configuration: the
// pendulum and MLQC fields of RunInfo. Returns the resolved RunSpec (an error
// if it does not parse or resolve).
absl::StatusOr<v1::RunSpec> ReadConfiguration(RunInfo* r) {
  // Configuration comes from the stored resolved configuration only
  // (resolved again, so that a field an older build did not store takes
  // core's default, not one restated here); never from the run key.
  absl::StatusOr<v1::RunSpec> spec = runner::FromJson(r->config_json);
  if (spec.ok() && !runner::Resolve(&*spec).ok()) spec = absl::InvalidArgumentError("unresolved");
  if (spec.ok() && spec->has_pendulum()) {
    const v1::PendulumConfig& p = spec->pendulum();
    r->dt = p.dt();
    r->trial_time = p.trial_time();
    r->g = p.g();
    r->m = p.m();
    r->l = p.l();
    r->m2 = p.m2();
    r->l2 = p.l2();
    r->switch_trial = p.switch_trial();
    r->control_cost = p.control_cost();
  }
  if (spec.ok() && spec->has_mlqc()) {
    const v1::MlqcConfig& q = spec->mlqc();
    r->modules = q.modules();
    r->tau = q.tau();
    r->b_floor = q.b_floor();
    r->learn_b = q.learn_b();
    r->learn_r = q.learn_r();
    r->preset = absl::AsciiStrToLower(v1::MlqcConfig::Preset_Name(q.preset()));
    r->exact_init = q.exact_init();
  }
  return spec;
}

// A new group of the runs like `r` (its configuration from `spec`).
Group NewGroup(const RunInfo& r, const absl::StatusOr<v1::RunSpec>& spec) {
  Group g;
  g.sweep = r.sweep;
  g.experiment = r.experiment;
  g.agent = r.agent;
  g.params = r.params;
  g.trials = r.trials;
  absl::StatusOr<runner::ConfigDiff> diff = spec.ok()
                                                ? runner::DifferencesFromDefault(*spec)
                                                : absl::StatusOr<runner::ConfigDiff>(spec.status());
  if (diff.ok()) {
    g.is_default = diff->is_default();
    g.config_diff = diff->all();
    g.env_diff = diff->env;
    g.env_key = diff->env_key;
  } else {
    g.config_diff = {{"config", "unresolved"}};
  }
  return g;
}

// The groups' labels (distinct within a sweep and agent) and their runs in
// seed order.
void FinishGroups(ReportData* data) {
  for (Group& g : data->groups) {
    for (size_t a = 0; a < g.aliases.size(); ++a) {
      // A key without parameters says "default" only of a configuration that
      // is the default; otherwise (an `mmrl run --set` stored by an older
      // build, whose keys omitted the overrides) the label shows what differs.
      const auto& params = g.aliases[a].empty() && !g.is_default ? g.config_diff : g.aliases[a];
      absl::StrAppend(&g.label, a ? " = " : "", LabelOf(params, g.trials));
    }
  }
  // Two groups of one agent in one sweep with the same label (standalone runs
  // with different --set): make the labels distinct.
  std::map<std::tuple<std::string, std::string, std::string, std::string>, int> seen;
  for (Group& g : data->groups) {
    const int n = ++seen[std::make_tuple(g.sweep, g.experiment, g.agent, g.label)];
    if (n > 1) absl::StrAppend(&g.label, " (config ", n, ")");
  }
  for (Group& g : data->groups) {
    std::stable_sort(g.runs.begin(), g.runs.end(),
                     [&](int a, int b) { return data->runs[a].seed < data->runs[b].seed; });
  }
}

absl::Status LoadRuns(ResultsReader& reader, ReportData* data) {
  MMRL_ASSIGN_OR_RETURN(std::vector<store::DoneRunRow> rows, reader.DoneRuns(data->sweep_filter));
  std::map<std::tuple<std::string, std::string, std::string, std::string>, int> group_of;
  std::vector<std::set<int64_t>> seeds_of;  // per group
  for (store::DoneRunRow& row : rows) {
    RunInfo r;
    r.run_id = row.run_id;
    r.sweep = std::move(row.sweep);
    r.run_key = std::move(row.run_key);
    r.experiment = std::move(row.experiment);
    r.agent = std::move(row.agent);
    r.seed = row.seed;
    r.trials = row.trials;
    r.config_json = std::move(row.config_json);
    r.params = ParamsOfKey(r.run_key);
    const absl::StatusOr<v1::RunSpec> spec = ReadConfiguration(&r);
    const auto key = std::make_tuple(r.sweep, r.experiment, r.agent, row.config_without_seed);
    auto [it, inserted] = group_of.emplace(key, static_cast<int>(data->groups.size()));
    if (inserted) {
      data->groups.push_back(NewGroup(r, spec));
      seeds_of.emplace_back();
    }
    Group& g = data->groups[it->second];
    if (std::find(g.aliases.begin(), g.aliases.end(), r.params) == g.aliases.end()) {
      g.aliases.push_back(r.params);
    }
    if (!seeds_of[it->second].insert(r.seed).second) {
      ++data->duplicate_runs;
      continue;
    }
    r.group = it->second;
    g.runs.push_back(static_cast<int>(data->runs.size()));
    data->runs.push_back(std::move(r));
  }
  FinishGroups(data);
  return absl::OkStatus();
}

// One pass over a run's trials, in trial order.
// Sums over a run's trials, per bin and over the final window.
struct TrialSums {
  explicit TrialSums(int bins)
      : steps(bins, 0), reward(bins, 0), count(bins, 0), reward_count(bins, 0) {}
  std::vector<double> steps, reward;
  std::vector<int> count, reward_count;
  double final_steps = 0, final_reward = 0;
  int final_n = 0, final_reward_n = 0;
};

// The bin and final-window means and the trials to criterion.
void FinishAggregate(const TrialSums& sums, bool hunting, bool use_t_up, int T, int bins,
                     RunAggregate* agg) {
  agg->bin_steps.resize(bins);
  agg->bin_reward.resize(bins);
  for (int b = 0; b < bins; ++b) {
    agg->bin_steps[b] = sums.count[b] > 0 ? sums.steps[b] / sums.count[b] : kNaN;
    agg->bin_reward[b] = sums.reward_count[b] > 0 ? sums.reward[b] / sums.reward_count[b] : kNaN;
  }
  agg->final_steps = sums.final_n > 0 ? sums.final_steps / sums.final_n : kNaN;
  agg->final_reward = sums.final_reward_n > 0 ? sums.final_reward / sums.final_reward_n : kNaN;
  if (hunting) {
    agg->trials_to_criterion = kInf;
    for (int b = 0; b < bins; ++b) {
      if (sums.count[b] == agg->bin && agg->bin_steps[b] <= kHuntingCriterionSteps) {
        agg->trials_to_criterion = std::min(T, (b + 1) * agg->bin);
        break;
      }
    }
  } else if (use_t_up) {
    // SPEC 8's L, the one definition the experiment tests use too (a trial
    // whose row is missing counts as a failure).
    agg->trials_to_criterion = checks::LearningTrial(agg->trial_upright);
  } else {
    agg->trials_to_criterion = kNaN;
  }
}

// A hunting run's module specialisation over the final window
// (module_trials.likelihood into `window_trials`).
absl::Status MeasureModules(ResultsReader& reader, const RunInfo& run, int T,
                            std::vector<TrialMetrics>& window_trials, RunAggregate* agg) {
  // The run's stored reduction of its final window (every run of a v8 build,
  // whatever its recording kept of module_trials), else its module rows.
  MMRL_ASSIGN_OR_RETURN(const std::vector<store::ModuleWindowRow> windows,
                        reader.ModuleWindows(run.run_id));
  if (std::optional<hunting::Specialisation> s =
          claims::SpecialisationFromWindows(windows, agg->final_first, T)) {
    if (s->modules > 0) agg->specialisation = std::move(*s);
    return absl::OkStatus();
  }
  bool any = false;
  MMRL_RETURN_IF_ERROR(reader.ForEachModuleTrial(
      run.run_id, agg->final_first, [&](const store::ModuleTrialRow& row) {
        if (row.trial < agg->final_first || row.trial > T || row.module < 0 || row.module > 1024)
          return;
        std::vector<double>& lik = window_trials[row.trial - 1].likelihood;
        if (static_cast<int>(lik.size()) <= row.module) lik.resize(row.module + 1, 0.0);
        lik[row.module] = row.likelihood.value_or(0.0);
        any = true;
      }));
  if (any) {
    hunting::Specialisation s = hunting::MeasureSpecialisation(window_trials, agg->final_first, T);
    if (s.modules > 0) agg->specialisation = std::move(s);
  }
  return absl::OkStatus();
}

absl::Status AggregateRun(ResultsReader& reader, const RunInfo& run, RunAggregate* agg) {
  const bool has_t_up = !reader.layout().upright_column.empty();
  const bool hunting = run.experiment == "hunting";
  const int T = std::max(1, run.trials);
  agg->bin = hunting ? kHuntingEpoch : std::max(1, (T + kMaxBinsPerRun - 1) / kMaxBinsPerRun);
  const int bins = (T + agg->bin - 1) / agg->bin;
  TrialSums sums(bins);
  agg->final_first = T - std::max(1, T / 5) + 1;
  // The final window as TrialMetrics, for MeasureSpecialisation.
  std::vector<TrialMetrics> window_trials;
  if (hunting) window_trials.resize(static_cast<size_t>(T));
  // The criterion follows the run's experiment, never the columns the store
  // happens to have: every store of schema 3+ has trials.upright_time, NULL in
  // a hunting run.
  const bool use_t_up = has_t_up && !hunting;
  if (use_t_up) agg->successes_t_up = 0;
  if (!hunting) {
    agg->trial_reward.assign(static_cast<size_t>(T), kNaN);
    agg->trial_steps.assign(static_cast<size_t>(T), 0);
    agg->trial_condition.assign(static_cast<size_t>(T), -1);
    agg->trial_upright.assign(static_cast<size_t>(T), kNaN);
  }

  // A run recorded as epochs (hunting only, with epochs that divide the bins
  // and start the final window: runner/sweep.cc) has its epochs' sums
  // instead of trials rows: the same bin and final-window sums (steps and
  // hunting rewards are integers, so their sums are exact in any order).
  MMRL_ASSIGN_OR_RETURN(const std::vector<store::TrialEpochRow> epochs,
                        reader.TrialEpochs(run.run_id));
  for (const store::TrialEpochRow& e : epochs) {
    if (e.first_trial < 1 || e.last_trial > T || e.last_trial < e.first_trial) continue;
    const int b = (e.first_trial - 1) / agg->bin;
    sums.steps[b] += static_cast<double>(e.steps);
    sums.count[b] += static_cast<int>(e.trials);
    if (e.reward.has_value()) {
      sums.reward[b] += *e.reward;
      sums.reward_count[b] += static_cast<int>(e.reward_trials);
    }
    if (e.first_trial >= agg->final_first) {
      sums.final_steps += static_cast<double>(e.steps);
      sums.final_n += static_cast<int>(e.trials);
      if (e.reward.has_value()) {
        sums.final_reward += *e.reward;
        sums.final_reward_n += static_cast<int>(e.reward_trials);
      }
    }
  }
  // (a run recorded as epochs has no trials rows: nothing more is read.)
  MMRL_RETURN_IF_ERROR(reader.ForEachTrial(run.run_id, [&](const store::TrialRow& row) {
    const int trial = row.trial();
    if (trial < 1 || trial > T) return;
    const int steps = row.steps();
    const std::optional<double> stored_reward = row.reward();
    const bool reward_null = !stored_reward.has_value();
    const double reward = stored_reward.value_or(0.0);
    const int b = (trial - 1) / agg->bin;
    if (!hunting) {
      agg->trial_reward[trial - 1] = reward_null ? kNaN : reward;
      agg->trial_steps[trial - 1] = steps;
      agg->trial_condition[trial - 1] = row.condition();
    }
    sums.steps[b] += steps;
    ++sums.count[b];
    if (!reward_null) {
      sums.reward[b] += reward;
      ++sums.reward_count[b];
    }
    if (trial >= agg->final_first) {
      sums.final_steps += steps;
      ++sums.final_n;
      if (!reward_null) {
        sums.final_reward += reward;
        ++sums.final_reward_n;
      }
      if (hunting) {
        TrialMetrics& m = window_trials[trial - 1];
        m.trial = trial;
        m.steps = steps;
        m.condition = row.condition();
      }
    }
    if (use_t_up) {
      const std::optional<double> upright = row.upright();
      agg->successes_t_up += upright.has_value() && *upright >= checks::kSuccessSeconds ? 1 : 0;
      if (upright.has_value()) agg->trial_upright[trial - 1] = *upright;
    }
  }));
  FinishAggregate(sums, hunting, use_t_up, T, bins, agg);
  if (hunting) MMRL_RETURN_IF_ERROR(MeasureModules(reader, run, T, window_trials, agg));
  return absl::OkStatus();
}

absl::Status LoadSnapshotArrays(ResultsReader& reader, int64_t run_id, int trial,
                                std::vector<SnapshotArray>* out) {
  MMRL_ASSIGN_OR_RETURN(std::vector<store::SnapshotRow> rows, reader.Snapshots(run_id, trial));
  for (store::SnapshotRow& row : rows) {
    SnapshotArray a;
    a.module = row.module;
    a.kind = std::move(row.kind);
    absl::StatusOr<std::vector<double>> values = ParseNumberArray(row.data);
    if (!values.ok()) {
      return absl::DataLossError(absl::StrCat("run ", run_id, " snapshot '", a.kind, "' module ",
                                              a.module, ": ", values.status().message()));
    }
    a.values = std::move(*values);
    out->push_back(std::move(a));
  }
  return absl::OkStatus();
}

// Aggregates runs first, first + stride, ... on a read-only connection of its own.
absl::Status AggregateRuns(const std::string& db_path, int first, int stride,
                           const std::vector<RunInfo>& runs, std::vector<RunAggregate>* out) {
  MMRL_ASSIGN_OR_RETURN(std::unique_ptr<ResultsReader> reader, ResultsReader::Open(db_path));
  MMRL_RETURN_IF_ERROR(reader->BeginRead());
  for (size_t i = static_cast<size_t>(first); i < runs.size(); i += static_cast<size_t>(stride)) {
    MMRL_RETURN_IF_ERROR(AggregateRun(*reader, runs[i], &(*out)[i]));
  }
  return reader->EndRead();
}

// What the store holds (ResultsReader::layout, which also refused a file that
// is not a results store), the names of the sweeps read and the count of runs
// not done.
absl::Status LoadSweeps(ResultsReader& reader, const std::optional<std::string>& sweep,
                        ReportData* data) {
  const store::StoreLayout& layout = reader.layout();
  data->schema_version = layout.schema_version;
  data->upright_column = layout.upright_column;
  data->has_t_up = !data->upright_column.empty();
  data->a21_source = layout.a21_source;
  data->has_a21 = !data->a21_source.empty();
  data->has_traces = layout.has_traces;
  if (sweep) {
    MMRL_ASSIGN_OR_RETURN(const bool found, reader.HasSweep(*sweep));
    if (!found) return absl::NotFoundError(absl::StrCat("no sweep named '", *sweep, "'"));
  }
  MMRL_ASSIGN_OR_RETURN(data->sweeps, reader.SweepNames(sweep));
  MMRL_ASSIGN_OR_RETURN(data->runs_not_done, reader.CountRunsNotDone(sweep));
  return absl::OkStatus();
}

// The per-run pass, the bulk of the work, on kReadThreads connections of
// their own (each run is written in one transaction and never changed once
// done, so every connection sees the same rows of the runs listed).
absl::Status AggregateAll(const std::string& db_path, ReportData* data) {
  data->aggregates.resize(data->runs.size());
  std::vector<absl::Status> results(kReadThreads);
  std::vector<std::thread> threads;
  for (int t = 0; t < kReadThreads; ++t) {
    threads.emplace_back([&, t] {
      results[t] = AggregateRuns(db_path, t, kReadThreads, data->runs, &data->aggregates);
    });
  }
  for (std::thread& th : threads) th.join();
  for (const absl::Status& s : results) MMRL_RETURN_IF_ERROR(s);

  return absl::OkStatus();
}

// Figure 3: the MMRL hunting run with the latest value/prediction snapshot.
absl::Status LoadFigure3(ResultsReader& reader, ReportData* data) {
  int best_trial = 0;
  for (size_t i = 0; i < data->runs.size(); ++i) {
    const RunInfo& r = data->runs[i];
    if (r.experiment != "hunting" || r.agent != "mmrl") continue;
    MMRL_ASSIGN_OR_RETURN(const std::optional<int> latest,
                          reader.LatestSnapshotTrial(r.run_id, "prediction"));
    if (latest && *latest > best_trial) {
      best_trial = *latest;
      data->fig3_run = static_cast<int>(i);
    }
  }
  if (data->fig3_run < 0) return absl::OkStatus();
  data->fig3_trial = best_trial;
  MMRL_RETURN_IF_ERROR(
      LoadSnapshotArrays(reader, data->runs[data->fig3_run].run_id, best_trial, &data->fig3));
  // Every seed of its group (SPEC 8 checks one run; the report also scores them all).
  const int group = data->runs[data->fig3_run].group;
  if (group < 0) return absl::OkStatus();
  for (int i : data->groups[group].runs) {
    MMRL_ASSIGN_OR_RETURN(const std::optional<int> latest,
                          reader.LatestSnapshotTrial(data->runs[i].run_id, "prediction"));
    if (!latest) continue;
    ReportData::RunSnapshots rs;
    rs.run = i;
    rs.trial = *latest;
    MMRL_RETURN_IF_ERROR(LoadSnapshotArrays(reader, data->runs[i].run_id, rs.trial, &rs.arrays));
    data->fig3_seeds.push_back(std::move(rs));
  }
  return absl::OkStatus();
}

// Figures 5, 6, 8c-e: every snapshot trial of the first run of each
// non-hunting group.
absl::Status LoadGroupSnapshots(ResultsReader& reader, ReportData* data) {
  for (size_t g = 0; g < data->groups.size(); ++g) {
    const Group& group = data->groups[g];
    if (group.experiment == "hunting" || group.runs.empty()) continue;
    const RunInfo& first = data->runs[group.runs.front()];
    MMRL_ASSIGN_OR_RETURN(const std::vector<int> trials, reader.SnapshotTrials(first.run_id));
    for (int trial : trials) {
      ReportData::GroupSnapshots gs;
      gs.group = static_cast<int>(g);
      gs.trial = trial;
      MMRL_RETURN_IF_ERROR(LoadSnapshotArrays(reader, first.run_id, trial, &gs.arrays));
      data->other_snapshots.push_back(std::move(gs));
    }
  }
  return absl::OkStatus();
}

// Figures 5 and 6 over all seeds: the latest snapshot of every MLQC run.
absl::Status LoadLatestModels(ResultsReader& reader, ReportData* data) {
  for (size_t i = 0; i < data->runs.size(); ++i) {
    const RunInfo& r = data->runs[i];
    if (r.experiment != "pendulum" || r.agent != "mlqc") continue;
    MMRL_ASSIGN_OR_RETURN(const std::optional<int> latest,
                          reader.LatestSnapshotTrial(r.run_id, "model"));
    if (!latest) continue;
    ReportData::RunSnapshots rs;
    rs.run = static_cast<int>(i);
    rs.trial = *latest;
    MMRL_RETURN_IF_ERROR(LoadSnapshotArrays(reader, r.run_id, rs.trial, &rs.arrays));
    data->latest_models.push_back(std::move(rs));
  }
  return absl::OkStatus();
}

// Figure 8: a21 (and b) per module and trial of every non-hunting run.
absl::Status LoadModuleSeries(ResultsReader& reader, ReportData* data) {
  for (size_t i = 0; i < data->runs.size(); ++i) {
    const RunInfo& run = data->runs[i];
    if (run.experiment == "hunting") continue;
    RunAggregate& agg = data->aggregates[i];
    const int T = std::max(1, run.trials);
    MMRL_RETURN_IF_ERROR(reader.ForEachA21AndB(run.run_id, [&](const store::ModuleMetricRow& row) {
      if (!row.value) return;
      if (row.trial < 1 || row.trial > T || row.module < 0 || row.module > 64) return;
      std::vector<std::vector<double>>& series = row.name == "b" ? agg.b : agg.a21;
      if (static_cast<int>(series.size()) <= row.module) {
        series.resize(row.module + 1, std::vector<double>(static_cast<size_t>(T), kNaN));
      }
      series[row.module][row.trial - 1] = *row.value;
    }));
  }
  return absl::OkStatus();
}

// Figure 8 in time: the handover metrics of every run with a switch schedule.
absl::Status LoadHandover(ResultsReader& reader, ReportData* data) {
  const std::vector<std::string> names = {"handover_delay", "false_switches"};
  for (size_t i = 0; i < data->runs.size(); ++i) {
    const RunInfo& run = data->runs[i];
    if (run.experiment != "pendulum" || run.switch_trial <= 0) continue;
    RunAggregate& agg = data->aggregates[i];
    const size_t T = static_cast<size_t>(std::max(1, run.trials));
    MMRL_RETURN_IF_ERROR(
        reader.ForEachTrialMetric(run.run_id, names, [&](const ResultsReader::TrialMetricRow& row) {
          if (row.trial < 1 || static_cast<size_t>(row.trial) > T) return;
          std::vector<double>& v =
              row.name == "handover_delay" ? agg.handover_delay : agg.false_switches;
          if (v.empty()) v.assign(T, kNaN);
          v[row.trial - 1] = row.value;
        }));
  }
  return absl::OkStatus();
}

// ReportData::a21: the first run of each non-hunting group, downsampled like
// the curves.
void DownsampleA21(ReportData* data) {
  for (size_t g = 0; g < data->groups.size(); ++g) {
    const Group& group = data->groups[g];
    if (group.experiment == "hunting" || group.runs.empty()) continue;
    ReportData::A21Series s;
    s.group = static_cast<int>(g);
    s.run = group.runs.front();
    const RunAggregate& agg = data->aggregates[s.run];
    s.bin = agg.bin;
    const int bins = static_cast<int>(agg.bin_steps.size());
    for (const std::vector<double>& per_trial : agg.a21) {
      std::vector<double>& out = s.per_module.emplace_back(bins, kNaN);
      for (int b = 0; b < bins; ++b) {
        double sum = 0;
        int n = 0;
        for (int t = b * s.bin; t < std::min<int>((b + 1) * s.bin, per_trial.size()); ++t) {
          if (!std::isnan(per_trial[t])) {
            sum += per_trial[t];
            ++n;
          }
        }
        if (n > 0) out[b] = sum / n;
      }
    }
    if (!s.per_module.empty()) data->a21.push_back(std::move(s));
  }
}

// Figure 4: a trace of an MLQC run with 2 modules (its latest traced
// trial), else of the first run with any.
absl::Status LoadTrace(ResultsReader& reader, ReportData* data) {
  int pick = -1, pick_trial = 0;
  for (size_t i = 0; i < data->runs.size(); ++i) {
    const RunInfo& r = data->runs[i];
    if (r.experiment == "hunting") continue;
    MMRL_ASSIGN_OR_RETURN(const std::optional<int> latest, reader.LatestTraceTrial(r.run_id));
    if (!latest) continue;
    const bool preferred = r.agent == "mlqc" && r.modules == 2;
    if (pick < 0 ||
        (preferred && !(data->runs[pick].agent == "mlqc" && data->runs[pick].modules == 2))) {
      pick = static_cast<int>(i);
      pick_trial = *latest;
    }
  }
  if (pick < 0) return absl::OkStatus();
  MMRL_ASSIGN_OR_RETURN(const std::optional<store::TraceRow> row,
                        reader.Trace(data->runs[pick].run_id, pick_trial));
  if (!row) return absl::OkStatus();
  ReportData::Trace t;
  t.run = pick;
  t.trial = pick_trial;
  absl::StatusOr<std::vector<std::string>> columns = ParseStringArray(row->columns);
  absl::StatusOr<std::vector<double>> values = ParseNumberArray(row->data);
  if (!columns.ok() || !values.ok() || columns->empty() || values->size() % columns->size() != 0) {
    return absl::DataLossError(absl::StrCat("run ", data->runs[pick].run_id, " trace of trial ",
                                            pick_trial, ": malformed columns or data"));
  }
  t.columns = std::move(*columns);
  t.data = std::move(*values);
  data->trace = std::move(t);
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<ReportData> LoadReportData(const std::string& db_path,
                                          const std::optional<std::string>& sweep,
                                          int optimum_nodes,
                                          const std::function<void(const ReportData&)>& runs_read) {
  ReportData data;
  data.optimum_nodes = optimum_nodes;
  data.db_path = db_path;
  data.sweep_filter = sweep;
  MMRL_ASSIGN_OR_RETURN(std::unique_ptr<ResultsReader> reader, ResultsReader::Open(db_path));
  MMRL_RETURN_IF_ERROR(LoadSweeps(*reader, sweep, &data));

  // Everything below reads one consistent snapshot of the file.
  MMRL_RETURN_IF_ERROR(reader->BeginRead());
  MMRL_RETURN_IF_ERROR(LoadRuns(*reader, &data));
  if (runs_read) runs_read(data);
  MMRL_ASSIGN_OR_RETURN(data.builds, reader->BuildSummary(sweep));
  MMRL_RETURN_IF_ERROR(AggregateAll(db_path, &data));
  MMRL_RETURN_IF_ERROR(LoadFigure3(*reader, &data));
  MMRL_RETURN_IF_ERROR(LoadGroupSnapshots(*reader, &data));
  MMRL_RETURN_IF_ERROR(LoadLatestModels(*reader, &data));
  if (data.has_a21) {
    MMRL_RETURN_IF_ERROR(LoadModuleSeries(*reader, &data));
    DownsampleA21(&data);
  }
  if (data.has_traces) MMRL_RETURN_IF_ERROR(LoadTrace(*reader, &data));
  MMRL_RETURN_IF_ERROR(LoadHandover(*reader, &data));
  MMRL_ASSIGN_OR_RETURN(data.sweep_claims, claims::EvaluateStoreClaims(*reader, sweep));
  MMRL_RETURN_IF_ERROR(reader->EndRead());
  return data;
}

}  // namespace mmrl::dashboard
