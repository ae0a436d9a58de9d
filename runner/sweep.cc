#include "runner/sweep.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <memory>
#include <set>

#include "absl/strings/str_cat.h"
#include "base/file.h"
#include "base/status_macros.h"
#include "core/hunting/hunting_env.h"
#include "google/protobuf/util/json_util.h"
#include "runner/claim_spec.h"
#include "runner/config.h"
#include "runner/json_depth.h"
#include "runner/recording.h"
#include "runner/registry.h"

namespace mmrl::runner {

absl::StatusOr<std::string> SweepValueText(const google::protobuf::Value& v) {
  switch (v.kind_case()) {
    case google::protobuf::Value::kNumberValue: {
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.17g", v.number_value());
      return std::string(buf);
    }
    case google::protobuf::Value::kStringValue:
      return v.string_value();
    case google::protobuf::Value::kBoolValue:
      return std::string(v.bool_value() ? "true" : "false");
    default:
      return absl::InvalidArgumentError("a value must be a number, a string or a boolean");
  }
}

namespace {

absl::Status Invalid(const std::string& where, const std::string& what) {
  return absl::InvalidArgumentError(absl::StrCat(where, ": ", what));
}

std::string BareKey(const std::string& key) {
  for (const char* scope : {"env.", "agent."}) {
    const std::string s(scope);
    if (key.rfind(s, 0) == 0) return key.substr(s.size());
  }
  return key;
}

bool ValidName(const std::string& name) {
  if (name.empty() || name.size() > 64) return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.' || c == '-';
  });
}

// Applies a map of overrides in key order; records the keys in *keys.
absl::Status ApplyMap(const std::string& where,
                      const google::protobuf::Map<std::string, google::protobuf::Value>& set,
                      v1::RunSpec* spec, std::set<std::string>* keys) {
  std::map<std::string, google::protobuf::Value> sorted(set.begin(), set.end());
  for (const auto& [key, value] : sorted) {
    absl::StatusOr<std::string> text = SweepValueText(value);
    if (!text.ok())
      return Invalid(absl::StrCat(where, ".set[\"", key, "\"]"), text.status().ToString());
    if (absl::Status s = ApplyOverride(spec, key, *text); !s.ok()) {
      return Invalid(absl::StrCat(where, ".set"), std::string(s.message()));
    }
    keys->insert(BareKey(key));
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<v1::Sweep> ParseSweepJson(const std::string& json, int max_depth) {
  if (absl::Status s = CheckJsonDepth(json, max_depth); !s.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("not a valid sweep: ", s.message()));
  }
  v1::Sweep sweep;
  google::protobuf::util::JsonParseOptions options;  // unknown fields are errors
  const auto status = google::protobuf::util::JsonStringToMessage(json, &sweep, options);
  if (!status.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("not a valid sweep: ", status.message().as_string()));
  }
  return sweep;
}

absl::StatusOr<std::string> ReadSweepText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot read sweep file '", path, "'"));
  std::string text(kMaxSweepFileBytes + 1, '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  if (in.bad()) return absl::NotFoundError(absl::StrCat("cannot read sweep file '", path, "'"));
  text.resize(static_cast<size_t>(in.gcount()));
  if (text.size() > kMaxSweepFileBytes) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": a sweep file may hold at most ", kMaxSweepFileBytes, " bytes"));
  }
  return text;
}

absl::StatusOr<v1::Sweep> ReadSweepFile(const std::string& path) {
  absl::StatusOr<std::string> text = ReadSweepText(path);
  if (!text.ok()) return text.status();
  absl::StatusOr<v1::Sweep> sweep = ParseSweepJson(*text);
  if (!sweep.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": ", sweep.status().message()));
  }
  return sweep;
}

std::string CanonicalSweepJson(const v1::Sweep& sweep) {
  std::string out;
  google::protobuf::util::JsonPrintOptions options;
  options.preserve_proto_field_names = true;
  const auto status = google::protobuf::util::MessageToJsonString(sweep, &out, options);
  return status.ok() ? out : std::string();
}

absl::StatusOr<std::string> RunKey(const v1::RunSpec& spec, const std::set<std::string>& keys) {
  std::set<std::string> bare;
  for (const std::string& key : keys) bare.insert(BareKey(key));
  std::string run_key = absl::StrCat(spec.experiment(), "/", spec.agent());
  for (const std::string& key : bare) {
    absl::StatusOr<std::string> text = ParameterText(spec, key);
    if (!text.ok()) return text.status();
    absl::StrAppend(&run_key, "/", key, "=", *text);
  }
  absl::StrAppend(&run_key, "/trials=", spec.trials(), "/seed=", spec.seed());
  return run_key;
}

absl::StatusOr<StudySeeds> ReadStudySeeds(const v1::Study& study, const std::string& where) {
  const std::string field = where + ".seeds";
  const google::protobuf::Value& v = study.seeds();
  StudySeeds seeds;
  auto in_range = [&](const std::string& name, int value) -> absl::Status {
    if (value < 1 || value > kMaxSeedsPerStudy) {
      return Invalid(name, absl::StrCat("must be in [1, ", kMaxSeedsPerStudy, "], got ", value));
    }
    return absl::OkStatus();
  };
  if (v.kind_case() == google::protobuf::Value::kNumberValue) {
    const double n = v.number_value();
    if (!(n >= 1 && n <= kMaxSeedsPerStudy) || n != std::floor(n)) {
      return Invalid(field, absl::StrCat("must be a whole number in [1, ", kMaxSeedsPerStudy,
                                         "] or {\"min\", \"max\", \"batch\"}, got ", n));
    }
    seeds.min = seeds.max = seeds.planned = static_cast<int>(n);
    if (study.planned_seeds() != 0) {
      return Invalid(where + ".planned_seeds", "only adaptive seeds ({min, max, batch}) have it");
    }
    return seeds;
  }
  if (v.kind_case() != google::protobuf::Value::kStructValue) {
    return Invalid(field,
                   "required: a number of seeds, or {\"min\": 10, \"max\": 40, "
                   "\"batch\": 10} for adaptive seeds");
  }
  // The object through protobuf's JSON parser, so that a misspelt key is named.
  std::string json;
  if (!google::protobuf::util::MessageToJsonString(v, &json).ok()) {
    return Invalid(field, "not a JSON object");
  }
  v1::SeedRange range;
  if (auto s = google::protobuf::util::JsonStringToMessage(json, &range); !s.ok()) {
    return Invalid(field, absl::StrCat(s.message().as_string(), " (its keys are min, max, batch)"));
  }
  MMRL_RETURN_IF_ERROR(in_range(field + ".min", range.min()));
  MMRL_RETURN_IF_ERROR(in_range(field + ".max", range.max()));
  MMRL_RETURN_IF_ERROR(in_range(field + ".batch", range.batch()));
  if (range.max() < range.min()) {
    return Invalid(field + ".max",
                   absl::StrCat("must be >= min (", range.min(), "), got ", range.max()));
  }
  seeds.adaptive = true;
  seeds.min = range.min();
  seeds.max = range.max();
  seeds.batch = range.batch();
  seeds.planned = study.planned_seeds() != 0 ? study.planned_seeds() : seeds.min;
  if (seeds.planned < seeds.min || seeds.planned > seeds.max) {
    return Invalid(where + ".planned_seeds",
                   absl::StrCat("must be in [min, max] = [", seeds.min, ", ", seeds.max, "], got ",
                                seeds.planned));
  }
  return seeds;
}

namespace {

using Axes = std::vector<std::pair<std::string, std::vector<std::string>>>;

// The checks of a study that do not depend on its agents.
absl::Status ValidateStudy(const v1::Study& study, const std::string& where) {
  const auto& experiments = KnownExperiments();
  if (std::find(experiments.begin(), experiments.end(), study.experiment()) == experiments.end()) {
    return Invalid(where + ".experiment", "unknown experiment '" + study.experiment() + "'");
  }
  if (study.agents().empty()) return Invalid(where + ".agents", "a study needs at least one agent");
  MMRL_RETURN_IF_ERROR(ReadStudySeeds(study, where).status());
  if (study.trials() < 1 || study.trials() > kMaxTrialsPerRun) {
    return Invalid(where + ".trials",
                   absl::StrCat("must be in [1, ", kMaxTrialsPerRun, "], got ", study.trials()));
  }
  const uint64_t first_seed = study.has_first_seed() ? study.first_seed() : 1;
  if (first_seed > static_cast<uint64_t>(INT64_MAX) - kMaxSeedsPerStudy) {
    return Invalid(where + ".first_seed", "must be below 2^63 - 100000");
  }
  MMRL_RETURN_IF_ERROR(ValidateRecording(study.recording(), where + ".recording"));
  if (!KeepsTrialRows(study.recording())) {
    // What the report and the claims read of a run recorded as epochs must be
    // whole epochs: Figure 2's 200-trial epochs (SPEC 3) and the final window.
    const int k = study.recording().epoch();
    if (study.experiment() != "hunting") {
      return Invalid(where + ".recording.trials",
                     "EPOCHS is for hunting studies: the pendulum's figures and checks (SPEC 8's "
                     "L, retention, Fig. 8) read every trial's upright time; record trials ALL");
    }
    if (kHuntingCurveEpoch % k != 0) {
      return Invalid(where + ".recording.epoch",
                     absl::StrCat("the report's learning curves and trials to criterion read ",
                                  kHuntingCurveEpoch, "-trial epochs, which ", k,
                                  " does not divide; use an epoch that divides ",
                                  kHuntingCurveEpoch, " (e.g. 200), or trials ALL"));
    }
    // ceil(T / k) epochs, a row per prey kind present in each (conditions).
    const int64_t rows =
        (static_cast<int64_t>(study.trials()) + k - 1) / k * hunting::kNumPreyKinds;
    if (rows > kMaxEpochRowsPerRun) {
      return Invalid(
          where + ".recording.epoch",
          absl::StrCat("epochs of ", k, " trials over ", study.trials(), " trials make up to ",
                       rows, " epoch rows a run, over the ", kMaxEpochRowsPerRun,
                       " a run's one message carries; use a longer epoch (e.g. 200)"));
    }
    const int first = FinalWindowFirst(study.trials());
    if ((first - 1) % k != 0) {
      return Invalid(
          where + ".recording.epoch",
          absl::StrCat("the final window (trials ", first, "..", study.trials(),
                       ", the last fifth, read by FINAL, SUCCESS and the report) does not start "
                       "on an epoch of ",
                       k, " trials; use an epoch that divides ", first - 1, ", or trials ALL"));
    }
  }
  if (!KeepsTrialRows(study.recording()) && !study.trace_trials().empty()) {
    return Invalid(where + ".trace_trials",
                   "a study recorded as epochs (recording.trials EPOCHS) keeps no per-trial row; "
                   "record its trials ALL to trace them");
  }
  return absl::OkStatus();
}

// The module_metrics names a study's recording keeps must be names its runs
// report (an agent of the study that reports none, e.g. the actor-critic
// beside MLQC, has nothing to filter): checked on one trial of the first run
// of each of its agents.
absl::Status CheckRecordedNames(const v1::Sweep& sweep, const std::vector<ExpandedRun>& runs) {
  for (int si = 0; si < sweep.studies_size(); ++si) {
    const v1::Recording& recording = sweep.studies(si).recording();
    if (recording.module_metrics().empty()) continue;
    const std::string where = absl::StrCat("studies[", si, "].recording");
    std::set<std::string> agents;
    TrialMetrics reported;  // the union of the agents' module metric names, as one module row
    reported.module_scalars.resize(1);
    std::set<std::string> names;
    for (const ExpandedRun& run : runs) {
      if (run.study != si || !agents.insert(run.spec.agent()).second) continue;
      absl::StatusOr<std::unique_ptr<Run>> made = MakeRun(run.spec);
      if (!made.ok()) return Invalid(where, std::string(made.status().message()));
      TrialMetrics trial;
      (*made)->RunTrial(&trial);
      if (trial.module_scalars.empty()) continue;
      for (const NamedValue& v : trial.module_scalars.front()) {
        if (names.insert(v.name).second) reported.module_scalars[0].push_back(v);
      }
    }
    if (names.empty()) reported.module_scalars.clear();
    MMRL_RETURN_IF_ERROR(CheckRecordedModuleMetrics(recording, reported, where));
  }
  return absl::OkStatus();
}

// Appends the axes of `grid` to *axes: each needs a key, not already on
// another axis (*axis_keys), and at least one value.
absl::Status AddAxes(const google::protobuf::RepeatedPtrField<v1::Axis>& grid,
                     const std::string& where, std::set<std::string>* axis_keys, Axes* axes) {
  for (int xi = 0; xi < grid.size(); ++xi) {
    const v1::Axis& axis = grid[xi];
    const std::string aw = absl::StrCat(where, ".grid[", xi, "]");
    if (axis.key().empty()) return Invalid(aw + ".key", "empty key");
    if (axis.values().empty()) return Invalid(aw + ".values", "an axis needs at least one value");
    if (!axis_keys->insert(BareKey(axis.key())).second) {
      return Invalid(aw + ".key", "parameter '" + axis.key() + "' appears on two axes");
    }
    std::vector<std::string> values;
    for (const auto& v : axis.values()) {
      absl::StatusOr<std::string> text = SweepValueText(v);
      if (!text.ok()) return Invalid(aw + ".values", std::string(text.status().message()));
      values.push_back(*text);
    }
    axes->emplace_back(axis.key(), std::move(values));
  }
  return absl::OkStatus();
}

// The runs of one grid point: one per seed, resolved and keyed; a key seen
// before (*seen) is a duplicate run.
absl::Status ExpandPoint(const v1::Study& study, int si, const v1::RunSpec& point,
                         const std::set<std::string>& keys, const std::string& where,
                         std::set<std::string>* seen, std::vector<ExpandedRun>* runs) {
  const uint64_t first_seed = study.has_first_seed() ? study.first_seed() : 1;
  const int seeds = ReadStudySeeds(study, where).value().planned;  // checked by ValidateStudy
  for (int k = 0; k < seeds; ++k) {
    ExpandedRun run;
    run.study = si;
    run.spec = point;
    run.spec.set_seed(first_seed + static_cast<uint64_t>(k));
    if (absl::Status s = Resolve(&run.spec); !s.ok())
      return Invalid(where, std::string(s.message()));
    absl::StatusOr<std::string> run_key = RunKey(run.spec, keys);
    if (!run_key.ok()) return Invalid(where, std::string(run_key.status().message()));
    run.run_key = *std::move(run_key);
    if (!seen->insert(run.run_key).second) {
      return Invalid(where, "the sweep expands to the run '" + run.run_key + "' twice");
    }
    runs->push_back(std::move(run));
  }
  return absl::OkStatus();
}

// Expands arm `ai` of a study: its base configuration (the study's and the
// arm's overrides), then every point of the grid (the study's axes, then the
// arm's; an odometer, the last axis fastest) times every seed.
absl::Status ExpandArm(const v1::Study& study, int si, int ai, const std::string& where,
                       std::set<std::string>* seen, std::vector<ExpandedRun>* runs) {
  const v1::AgentArm& arm = study.agents(ai);
  const std::string arm_where = absl::StrCat(where, ".agents[", ai, "]");
  absl::StatusOr<v1::RunSpec> base = NewRunSpec(study.experiment(), arm.agent());
  if (!base.ok()) return Invalid(arm_where + ".agent", std::string(base.status().message()));
  base->set_trials(study.trials());
  *base->mutable_snapshot_trials() = study.snapshot_trials();
  *base->mutable_trace_trials() = study.trace_trials();
  std::set<std::string> keys;
  MMRL_RETURN_IF_ERROR(ApplyMap(where, study.set(), &*base, &keys));
  MMRL_RETURN_IF_ERROR(ApplyMap(arm_where, arm.set(), &*base, &keys));
  // Only a recording that keeps less is named in the run's configuration: its
  // module part only for a modular agent (one with module rows to keep), so a
  // study that spells out the default, or the actor-critic beside MLQC, stores
  // the same runs.config text, hence the same run (runs.identity), as without
  // it; its trials part (EPOCHS) for every agent, since it changes what every
  // run stores.
  if (!KeepsTrialRows(study.recording())) {
    base->mutable_recording()->set_trials(study.recording().trials());
    base->mutable_recording()->set_epoch(study.recording().epoch());
    base->mutable_recording()->set_module_trials(v1::Recording::NONE);
  }
  if (!KeepsAllModuleRows(study.recording()) || !study.recording().module_metrics().empty()) {
    v1::RunSpec probe = *base;
    *probe.mutable_recording() = study.recording();
    if (Resolve(&probe).ok()) {
      absl::StatusOr<std::unique_ptr<Run>> run = MakeRun(probe);
      if (run.ok() && (*run)->num_modules() > 0) *base->mutable_recording() = study.recording();
    }
  }
  Axes axes;
  std::set<std::string> axis_keys;
  MMRL_RETURN_IF_ERROR(AddAxes(study.grid(), where, &axis_keys, &axes));
  MMRL_RETURN_IF_ERROR(AddAxes(arm.grid(), arm_where, &axis_keys, &axes));
  for (const auto& [key, values] : axes) keys.insert(BareKey(key));
  std::vector<size_t> at(axes.size(), 0);
  for (bool more = true; more;) {
    v1::RunSpec point = *base;
    for (size_t x = 0; x < axes.size(); ++x) {
      if (absl::Status s = ApplyOverride(&point, axes[x].first, axes[x].second[at[x]]); !s.ok()) {
        return Invalid(arm_where + ".grid", std::string(s.message()));
      }
    }
    MMRL_RETURN_IF_ERROR(ExpandPoint(study, si, point, keys, arm_where, seen, runs));
    more = false;
    for (size_t x = axes.size(); x-- > 0;) {
      if (++at[x] < axes[x].second.size()) {
        more = true;
        break;
      }
      at[x] = 0;
    }
  }
  return absl::OkStatus();
}

}  // namespace

namespace {

uint64_t SaturatingMul(uint64_t a, uint64_t b) {
  return b != 0 && a > UINT64_MAX / b ? UINT64_MAX : a * b;
}

uint64_t GridPoints(const google::protobuf::RepeatedPtrField<v1::Axis>& grid) {
  uint64_t points = 1;
  for (const v1::Axis& axis : grid) points = SaturatingMul(points, axis.values_size());
  return points;
}

}  // namespace

uint64_t CountSweepRuns(const v1::Sweep& sweep, bool at_most) {
  uint64_t runs = 0;
  for (const v1::Study& study : sweep.studies()) {
    const absl::StatusOr<StudySeeds> s = ReadStudySeeds(study, "");
    const uint64_t seeds = !s.ok() ? 0 : static_cast<uint64_t>(at_most ? s->max : s->planned);
    const uint64_t per_arm = SaturatingMul(GridPoints(study.grid()), seeds);
    for (const v1::AgentArm& arm : study.agents()) {
      const uint64_t arm_runs = SaturatingMul(per_arm, GridPoints(arm.grid()));
      runs = arm_runs > UINT64_MAX - runs ? UINT64_MAX : runs + arm_runs;
    }
  }
  return runs;
}

absl::StatusOr<std::vector<ExpandedRun>> ExpandSweep(const v1::Sweep& sweep, size_t max_runs) {
  if (!ValidName(sweep.name())) {
    return Invalid("name", "'" + sweep.name() +
                               "' is not a valid sweep name ([A-Za-z0-9_.-], 1 to 64 characters)");
  }
  if (sweep.studies().empty()) return Invalid("studies", "a sweep needs at least one study");
  for (int si = 0; si < sweep.studies_size(); ++si) {
    MMRL_RETURN_IF_ERROR(ValidateStudy(sweep.studies(si), absl::StrCat("studies[", si, "]")));
  }
  // Refuse an oversized sweep before building any of it.
  // An adaptive study counts at its max seeds: the runs it may grow to.
  if (const uint64_t count = CountSweepRuns(sweep, /*at_most=*/true); count > max_runs) {
    const bool grows = count != CountSweepRuns(sweep);
    return Invalid(
        "studies",
        absl::StrCat("the sweep expands to ",
                     count == UINT64_MAX ? "more than 2^64" : absl::StrCat(count),
                     grows ? " runs at its adaptive seeds' max" : " runs", "; the limit is ",
                     max_runs, " (--max-runs-per-sweep; or split the sweep)"));
  }
  std::vector<ExpandedRun> runs;
  std::set<std::string> seen;
  for (int si = 0; si < sweep.studies_size(); ++si) {
    const v1::Study& study = sweep.studies(si);
    const std::string where = absl::StrCat("studies[", si, "]");
    for (int ai = 0; ai < study.agents_size(); ++ai) {
      MMRL_RETURN_IF_ERROR(ExpandArm(study, si, ai, where, &seen, &runs));
    }
  }
  MMRL_RETURN_IF_ERROR(CheckRecordedNames(sweep, runs));
  MMRL_RETURN_IF_ERROR(ValidateClaims(sweep, runs));
  return runs;
}

}  // namespace mmrl::runner
