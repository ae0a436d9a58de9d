// `mmrl diff`: two runs, or two configurations (groups of runs that differ
// only by seed), side by side: the configuration fields that differ, the
// provenance that differs, and the difference in final performance (the
// store's run_summary `final`: the mean of the last fifth of the trials,
// claims' FINAL).
//
// Two groups are compared seed by seed (agents run with one seed face the
// same prey kinds, starts and noise: common random numbers), over the seeds
// both have done: d_s = A_s - B_s, with
//   - the mean of d_s and its Student-t 95% interval (n - 1 df; fixed n, the
//     classical paired t interval, dashboard/stats.h),
//   - the two-sided Wilcoxon signed-rank test of d_s (Wilcoxon 1945; exact
//     for small n without ties, dashboard/stats.h),
//   - the anytime-valid sign confidence sequence on q = P(A better | no tie)
//     (stats/paired.h SignCs: Robbins 1970's beta-binomial mixture), valid
//     however the seeds were chosen to stop.
#include <cctype>
#include <cmath>
#include <filesystem>
#include <map>
#include <optional>
#include <ostream>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "base/exit_codes.h"
#include "base/flags.h"
#include "client/compare_commands.h"
#include "dashboard/stats.h"
#include "mmrl/v1/sweep.pb.h"
#include "runner/claim_spec.h"
#include "runner/config.h"
#include "runner/config_fields.h"
#include "server/store/results_reader.h"
#include "stats/paired.h"

namespace mmrl::cli {
namespace {

const std::vector<FlagSpec> kFlags = {
    {"db", "FILE", "results database to read (opened read-only)"},
    {"a", "SELECTOR",
     "group A: key=value[,key=value...] (experiment, agent, trials, configuration fields)"},
    {"b", "SELECTOR", "group B, as --a"},
    {"sweep", "NAME", "only this sweep's runs (run keys and selectors)"},
    {"json", "", "print one JSON object instead of text"},
};

constexpr const char* kHelp =
    R"(usage: mmrl diff --db FILE RUN_A RUN_B [--sweep NAME] [--json]
       mmrl diff --db FILE --a SELECTOR --b SELECTOR [--sweep NAME] [--json]

Compares two runs (each a run id or a run key; a key that several sweeps hold
needs --sweep) or two configurations (every done run a selector matches, e.g.
--a agent=mmrl --b agent=flat-q; --a agent=mmrl,modules=2,trials=5000; values
as in sweep files, fields as --set names them; a selector must match one
configuration and trial count, its runs differing only by seed). Prints the configuration fields that differ,
the provenance that differs (build, numerics fingerprint, host), and the
difference in final performance (the mean of the last fifth of the trials:
steps for hunting, reward for the pendulum; the run_summary view's `final`).
Groups are paired by seed over the seeds both have done: the mean of A - B with
its Student-t 95% interval, the two-sided Wilcoxon signed-rank test, and the
anytime-valid sign confidence sequence on P(A better) (Robbins 1970). A
(configuration, seed) held twice (overlapping sweeps) counts once.

options:
)";

int Usage(std::ostream& err, const std::string& message) {
  err << "mmrl diff: " << message << "\ntry 'mmrl diff --help'\n";
  return kExitUsage;
}

int Failure(std::ostream& err, const std::string& message) {
  err << "mmrl diff: " << message << "\n";
  return kExitFailure;
}

using Provenance = std::vector<std::pair<std::string, std::string>>;

// One side: its runs by seed (one per seed), their configuration, provenance.
struct Side {
  std::string label;  // "run 12" or the selector
  std::map<int64_t, store::RunSummaryRow> by_seed;
  std::vector<runner::FlatField> config;                    // of its (one) configuration
  std::map<std::string, std::set<std::string>> provenance;  // column -> values
  int64_t unknown_provenance = 0;                           // runs without a provenance row
  int duplicates = 0;                                       // (configuration, seed) held twice
};

// The columns of a provenance row that describe the build and the host (the
// process id, timing and attempt differ between any two runs).
bool Compared(const std::string& column) {
  return column != "pid" && column != "started_at" && column != "finished_at" &&
         column != "duration_s" && column != "attempt" && column != "threads";
}

absl::Status AddProvenance(store::ResultsReader& reader, const store::RunSummaryRow& row,
                           Side* side) {
  absl::StatusOr<std::optional<Provenance>> p = reader.RunProvenance(row.run_id);
  if (!p.ok()) return p.status();
  if (!*p) {
    ++side->unknown_provenance;
    return absl::OkStatus();
  }
  for (const auto& [column, value] : **p) {
    if (Compared(column)) side->provenance[column].insert(value);
  }
  return absl::OkStatus();
}

// A group's selector: a claim's arm (experiment, agent, configuration
// fields) and, optionally, the runs' trial count (not configuration, but a
// run of 10 000 trials is not one of 5 000).
struct Selector {
  v1::ArmSelector arm;
  std::optional<int> trials;
};

// "agent=mmrl,modules=4,trials=5000" as a Selector (values as strings:
// claims' matching compares canonical texts, so "4", "4.0" and
// "hunter_first" work).
absl::StatusOr<Selector> ParseSelector(const std::string& flag, const std::string& text) {
  Selector sel;
  v1::ArmSelector& s = sel.arm;
  const std::vector<std::string> parts = absl::StrSplit(text, ',', absl::SkipWhitespace());
  for (const std::string& part : parts) {
    const size_t eq = part.find('=');
    if (eq == std::string::npos || eq == 0)
      return absl::InvalidArgumentError(
          absl::StrCat("--", flag, ": expected key=value, got '", part, "'"));
    const std::string key = part.substr(0, eq), value = part.substr(eq + 1);
    if (key == "experiment") {
      s.set_experiment(value);
    } else if (key == "agent") {
      s.set_agent(value);
    } else if (key == "trials") {
      int t = 0;
      if (!absl::SimpleAtoi(value, &t) || t < 1)
        return absl::InvalidArgumentError(
            absl::StrCat("--", flag, ": trials must be a positive integer, got '", value, "'"));
      sel.trials = t;
    } else {
      (*s.mutable_where())[key].set_string_value(value);
    }
  }
  if (s.experiment().empty() && s.agent().empty() && s.where().empty() && !sel.trials)
    return absl::InvalidArgumentError(absl::StrCat("--", flag, " selects nothing: give key=value"));
  return sel;
}

// Resolves a run given as a run id or a run key.
absl::StatusOr<store::RunSummaryRow> FindRun(store::ResultsReader& reader, const std::string& text,
                                             const std::optional<std::string>& sweep) {
  store::RunFilter filter;
  filter.sweep = sweep;
  int64_t id = 0;
  if (absl::SimpleAtoi(text, &id)) {
    filter.run_id = id;
  } else {
    filter.run_key = text;
  }
  std::vector<store::RunSummaryRow> found;
  absl::Status s =
      reader.ForEachRunSummary(filter, [&](const store::RunSummaryRow& r) { found.push_back(r); });
  if (!s.ok()) return s;
  if (found.empty())
    return absl::NotFoundError(absl::StrCat("no run ", filter.run_id ? "with id " : "with key ",
                                            text, sweep ? " in sweep " + *sweep : "",
                                            " (mmrl export --db FILE lists the runs)"));
  if (found.size() > 1) {
    std::vector<std::string> where;
    for (const auto& r : found) where.push_back(absl::StrCat(r.run_id, " (", r.sweep, ")"));
    return absl::InvalidArgumentError(absl::StrCat("run key ", text, " names ", found.size(),
                                                   " runs: ", absl::StrJoin(where, ", "),
                                                   "; give a run id or --sweep"));
  }
  if (found[0].status != "done")
    return absl::FailedPreconditionError(
        absl::StrCat("run ", found[0].run_id, " is ", found[0].status, ", not done"));
  return found[0];
}

absl::StatusOr<std::vector<runner::FlatField>> ConfigOf(const store::RunSummaryRow& row) {
  absl::StatusOr<v1::RunSpec> spec = runner::FromJson(row.config_json);
  if (!spec.ok()) return spec.status();
  return runner::FlatConfig(*spec);
}

// The done runs `selector` picks, as one configuration; INVALID_ARGUMENT
// naming the fields that vary when it picks several.
absl::Status SelectGroup(store::ResultsReader& reader, const std::string& flag,
                         const Selector& selector, const std::optional<std::string>& sweep,
                         Side* side) {
  store::RunFilter filter;
  filter.sweep = sweep;
  std::vector<store::RunSummaryRow> rows;
  absl::Status bad;
  absl::Status s = reader.ForEachRunSummary(filter, [&](const store::RunSummaryRow& r) {
    if (r.status != "done" || !bad.ok()) return;
    if (selector.trials && r.trials != *selector.trials) return;
    absl::StatusOr<v1::RunSpec> spec = runner::FromJson(r.config_json);
    if (!spec.ok()) return;  // a configuration this build cannot read selects nothing
    absl::StatusOr<bool> yes = runner::Selects(selector.arm, *spec, "--" + flag);
    if (!yes.ok()) {
      bad = yes.status();
      return;
    }
    if (*yes) rows.push_back(r);
  });
  if (!s.ok()) return s;
  if (!bad.ok()) return bad;
  if (rows.empty())
    return absl::NotFoundError(
        absl::StrCat("--", flag, " selects no done run", sweep ? " of sweep " + *sweep : ""));
  // One configuration: the (experiment, agent, trials, flattened configuration).
  std::map<std::string, std::vector<const store::RunSummaryRow*>> configs;
  for (const auto& r : rows) {
    configs[absl::StrCat(r.experiment, "/", r.agent, " ", r.trials, " ", r.config_flat)].push_back(
        &r);
  }
  if (configs.size() > 1) {
    std::map<std::string, std::set<std::string>> values;
    for (const auto& [key, runs] : configs) {
      values["agent"].insert(runs[0]->agent);
      values["trials"].insert(std::to_string(runs[0]->trials));
      absl::StatusOr<std::vector<runner::FlatField>> c = ConfigOf(*runs[0]);
      if (!c.ok()) continue;
      for (const auto& f : *c) values[f.key].insert(f.value);
    }
    std::vector<std::string> vary;
    for (const auto& [key, v] : values) {
      if (v.size() > 1) vary.push_back(absl::StrCat(key, " (", absl::StrJoin(v, ", "), ")"));
    }
    return absl::InvalidArgumentError(absl::StrCat("--", flag, " selects ", configs.size(),
                                                   " configurations; add one value of each field "
                                                   "that varies among them to it: ",
                                                   absl::StrJoin(vary, "; ")));
  }
  for (const auto* r : configs.begin()->second) {
    auto [it, inserted] = side->by_seed.emplace(r->seed, *r);  // rows in run_id order: lowest kept
    if (!inserted) ++side->duplicates;
  }
  absl::StatusOr<std::vector<runner::FlatField>> c = ConfigOf(side->by_seed.begin()->second);
  if (!c.ok()) return c.status();
  side->config = *std::move(c);
  for (const auto& [seed, r] : side->by_seed) {
    if (absl::Status p = AddProvenance(reader, r, side); !p.ok()) return p;
  }
  return absl::OkStatus();
}

std::string Num(double x) {
  if (std::isnan(x)) return "n/a";
  if (std::isinf(x)) return x > 0 ? "never" : "-inf";
  return absl::StrFormat("%.4g", x);
}
std::string JsonNum(double x) { return std::isfinite(x) ? runner::ShortestDouble(x) : "null"; }
std::string JsonStr(const std::string& s) {
  std::string q = "\"";
  for (unsigned char c : s) {
    if (c == '"' || c == '\\') q += '\\';
    if (c < 0x20) {
      q += absl::StrFormat("\\u%04x", c);
      continue;
    }
    q += static_cast<char>(c);
  }
  return q + "\"";
}
std::string JsonStrings(const std::set<std::string>& v) {
  std::vector<std::string> q;
  for (const auto& s : v) q.push_back(JsonStr(s));
  return absl::StrCat("[", absl::StrJoin(q, ","), "]");
}

}  // namespace

int CmdDiff(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err) {
  absl::StatusOr<ParsedArgs> args = ParseArgs(argv, kFlags);
  if (!args.ok()) return Usage(err, std::string(args.status().message()));
  if (args->help) {
    out << kHelp << FlagHelp(kFlags);
    return kExitOk;
  }
  if (!args->Get("db")) return Usage(err, "--db is required");
  const bool groups = args->Has("a") || args->Has("b");
  if (groups && !(args->Has("a") && args->Has("b"))) return Usage(err, "--a and --b go together");
  if (groups && !args->positional.empty())
    return Usage(err, "give two runs or --a and --b, not both");
  if (!groups && args->positional.size() != 2)
    return Usage(err, "expected two runs (run ids or run keys), or --a and --b");
  std::optional<Selector> sel_a, sel_b;
  if (groups) {
    absl::StatusOr<Selector> a = ParseSelector("a", *args->Get("a"));
    if (!a.ok()) return Usage(err, std::string(a.status().message()));
    absl::StatusOr<Selector> b = ParseSelector("b", *args->Get("b"));
    if (!b.ok()) return Usage(err, std::string(b.status().message()));
    sel_a = *a;
    sel_b = *b;
  }
  const std::string db = *args->Get("db");
  const std::optional<std::string> sweep = args->Get("sweep");
  if (!std::filesystem::exists(db)) return Usage(err, "no database at '" + db + "'");
  absl::StatusOr<std::unique_ptr<store::ResultsReader>> reader = store::ResultsReader::Open(db);
  if (!reader.ok()) return Usage(err, std::string(reader.status().message()));
  if (absl::Status s = (*reader)->BeginRead(); !s.ok())
    return Failure(err, std::string(s.message()));
  if (sweep) {
    absl::StatusOr<bool> has = (*reader)->HasSweep(*sweep);
    if (!has.ok()) return Failure(err, std::string(has.status().message()));
    if (!*has) return Usage(err, absl::StrCat("no sweep '", *sweep, "' in ", db));
  }

  Side a, b;
  if (groups) {
    a.label = *args->Get("a");
    b.label = *args->Get("b");
    for (auto [flag, sel, side] : {std::tuple("a", &*sel_a, &a), std::tuple("b", &*sel_b, &b)}) {
      absl::Status s = SelectGroup(**reader, flag, *sel, sweep, side);
      if (absl::IsInvalidArgument(s) || absl::IsNotFound(s))
        return Usage(err, std::string(s.message()));
      if (!s.ok()) return Failure(err, std::string(s.message()));
    }
  } else {
    for (auto [text, side] :
         {std::pair(&args->positional[0], &a), std::pair(&args->positional[1], &b)}) {
      absl::StatusOr<store::RunSummaryRow> r = FindRun(**reader, *text, sweep);
      if (!r.ok()) {
        return absl::IsInternal(r.status()) || absl::IsUnavailable(r.status())
                   ? Failure(err, std::string(r.status().message()))
                   : Usage(err, std::string(r.status().message()));
      }
      side->label = absl::StrCat("run ", r->run_id, " ", r->run_key);
      absl::StatusOr<std::vector<runner::FlatField>> c = ConfigOf(*r);
      if (!c.ok()) return Usage(err, absl::StrCat("run ", r->run_id, ": ", c.status().message()));
      side->config = *std::move(c);
      if (absl::Status p = AddProvenance(**reader, *r, side); !p.ok())
        return Failure(err, std::string(p.message()));
      side->by_seed.emplace(r->seed, *std::move(r));
    }
  }
  (void)(*reader)->EndRead();

  // Configuration: experiment, agent, then every field either side has.
  const store::RunSummaryRow& ra = a.by_seed.begin()->second;
  const store::RunSummaryRow& rb = b.by_seed.begin()->second;
  struct Difference {
    std::string key, a, b;  // "" : the side has no such field
  };
  std::vector<Difference> config_diffs;
  if (ra.experiment != rb.experiment)
    config_diffs.push_back({"experiment", ra.experiment, rb.experiment});
  if (ra.agent != rb.agent) config_diffs.push_back({"agent", ra.agent, rb.agent});
  {
    std::map<std::string, std::string> va, vb;
    std::vector<std::string> order;
    for (const auto& f : a.config) {
      va[f.key] = f.value;
      order.push_back(f.key);
    }
    for (const auto& f : b.config) {
      if (!va.count(f.key)) order.push_back(f.key);
      vb[f.key] = f.value;
    }
    for (const std::string& k : order) {
      if (va[k] != vb[k]) config_diffs.push_back({k, va[k], vb[k]});
    }
  }
  if (ra.trials != rb.trials)
    config_diffs.push_back({"trials", std::to_string(ra.trials), std::to_string(rb.trials)});
  // Provenance: the columns whose sets of values differ.
  struct ProvDiff {
    std::string column;
    std::set<std::string> a, b;
  };
  std::vector<ProvDiff> prov_diffs;
  {
    std::set<std::string> columns;
    for (const auto& [c, v] : a.provenance) columns.insert(c);
    for (const auto& [c, v] : b.provenance) columns.insert(c);
    for (const std::string& c : columns) {
      if (a.provenance[c] != b.provenance[c])
        prov_diffs.push_back({c, a.provenance[c], b.provenance[c]});
    }
  }

  // Final performance, paired by seed.
  const bool hunting = ra.experiment == "hunting";
  const bool higher_is_better = !hunting;
  std::vector<double> xa, xb, d;
  std::vector<int64_t> seeds;
  int only_a = 0, only_b = 0;
  for (const auto& [seed, r] : a.by_seed) {
    auto it = b.by_seed.find(seed);
    if (it == b.by_seed.end() || !r.final || !it->second.final) {
      ++only_a;
      continue;
    }
    seeds.push_back(seed);
    xa.push_back(*r.final);
    xb.push_back(*it->second.final);
    d.push_back(*r.final - *it->second.final);
  }
  for (const auto& [seed, r] : b.by_seed) {
    if (!a.by_seed.count(seed)) ++only_b;
  }
  if (!groups) {  // two runs: one pair, whatever their seeds
    seeds = {ra.seed};
    xa = {ra.final.value_or(NAN)};
    xb = {rb.final.value_or(NAN)};
    d = {xa[0] - xb[0]};
    only_a = only_b = 0;
  }
  auto mean_of = [](const std::vector<double>& x) {
    double s = 0;
    for (double v : x) s += v;
    return x.empty() ? NAN : s / static_cast<double>(x.size());
  };
  const dashboard::MeanInterval t = dashboard::StudentTInterval(d);
  const dashboard::SignedRank w = dashboard::WilcoxonSignedRank(xa, xb);
  stats::SignCs sign(0.05, higher_is_better);
  for (size_t i = 0; i < xa.size(); ++i) {
    if (!std::isnan(xa[i]) && !std::isnan(xb[i])) sign.AddPair(xa[i], xb[i]);
  }
  const stats::Interval q = sign.cs().interval();
  const std::string metric = hunting ? "mean steps per trial" : "mean reward per trial";
  const bool paired = groups && d.size() >= 2;

  if (args->Has("json")) {
    out << "{\"a\":{\"label\":" << JsonStr(a.label) << ",\"runs\":" << a.by_seed.size()
        << ",\"duplicates\":" << a.duplicates << ",\"unknown_provenance\":" << a.unknown_provenance
        << "},\"b\":{\"label\":" << JsonStr(b.label) << ",\"runs\":" << b.by_seed.size()
        << ",\"duplicates\":" << b.duplicates << ",\"unknown_provenance\":" << b.unknown_provenance
        << "},\"config\":[";
    for (size_t i = 0; i < config_diffs.size(); ++i) {
      const auto& c = config_diffs[i];
      out << (i ? "," : "") << "{\"key\":" << JsonStr(c.key)
          << ",\"a\":" << (c.a.empty() ? "null" : JsonStr(c.a))
          << ",\"b\":" << (c.b.empty() ? "null" : JsonStr(c.b)) << "}";
    }
    out << "],\"provenance\":[";
    for (size_t i = 0; i < prov_diffs.size(); ++i) {
      const auto& p = prov_diffs[i];
      out << (i ? "," : "") << "{\"column\":" << JsonStr(p.column) << ",\"a\":" << JsonStrings(p.a)
          << ",\"b\":" << JsonStrings(p.b) << "}";
    }
    if (ra.experiment != rb.experiment) {  // steps and rewards do not compare
      out << "],\"final\":null}\n";
      return kExitOk;
    }
    out << "],\"final\":{\"metric\":" << JsonStr(ra.final_metric)
        << ",\"higher_is_better\":" << (higher_is_better ? "true" : "false")
        << ",\"pairs\":" << d.size() << ",\"seeds_only_a\":" << only_a
        << ",\"seeds_only_b\":" << only_b << ",\"mean_a\":" << JsonNum(mean_of(xa))
        << ",\"mean_b\":" << JsonNum(mean_of(xb)) << ",\"mean_difference\":" << JsonNum(mean_of(d));
    if (paired) {
      out << ",\"t95\":{\"lo\":" << JsonNum(t.lo) << ",\"hi\":" << JsonNum(t.hi)
          << ",\"sd\":" << JsonNum(t.sd) << "},\"wilcoxon\":{\"p\":" << JsonNum(w.p)
          << ",\"exact\":" << (w.exact ? "true" : "false") << ",\"w_plus\":" << JsonNum(w.w_plus)
          << ",\"nonzero\":" << w.nonzero << "},\"sign_cs\":{\"wins\":" << sign.wins()
          << ",\"ties\":" << sign.ties() << ",\"q_lo\":" << JsonNum(q.lo)
          << ",\"q_hi\":" << JsonNum(q.hi) << "}";
    }
    out << "}}\n";
    return kExitOk;
  }

  out << "A: " << a.label
      << absl::StrFormat(" (%d run%s)", a.by_seed.size(), a.by_seed.size() == 1 ? "" : "s")
      << "\nB: " << b.label
      << absl::StrFormat(" (%d run%s)", b.by_seed.size(), b.by_seed.size() == 1 ? "" : "s") << "\n";
  for (const Side* s : {&a, &b}) {
    if (s->duplicates > 0)
      out << absl::StrFormat(
          "  (%s: %d run(s) repeat a (configuration, seed) of another sweep; "
          "counted once, the lowest run id)\n",
          s == &a ? "A" : "B", s->duplicates);
  }
  out << "\nconfiguration: "
      << (config_diffs.empty() ? "the same" : absl::StrCat(config_diffs.size(), " field(s) differ"))
      << "\n";
  for (const auto& c : config_diffs) {
    out << absl::StrFormat("  %-22s A %-20s B %s\n", c.key, c.a.empty() ? "-" : c.a,
                           c.b.empty() ? "-" : c.b);
  }
  out << "\nprovenance: ";
  if (a.provenance.empty() && b.provenance.empty()) {
    out << "unknown for both (no provenance rows)\n";
  } else if (prov_diffs.empty()) {
    out << "the same build and host(s)\n";
  } else {
    out << prov_diffs.size() << " column(s) differ\n";
    for (const auto& p : prov_diffs) {
      out << absl::StrFormat("  %-12s A %s\n  %-12s B %s\n", p.column, absl::StrJoin(p.a, " | "),
                             "", absl::StrJoin(p.b, " | "));
    }
  }
  for (const Side* s : {&a, &b}) {
    if (s->unknown_provenance > 0)
      out << absl::StrFormat("  %s: %d run(s) of unknown provenance\n", s == &a ? "A" : "B",
                             s->unknown_provenance);
  }
  if (ra.experiment != rb.experiment) {
    out << "\nfinal performance: not compared (" << ra.experiment << " " << ra.final_metric
        << " against " << rb.experiment << " " << rb.final_metric << ")\n";
    return kExitOk;
  }
  out << "\nfinal performance (" << metric << ", last fifth of the trials; "
      << (higher_is_better ? "higher" : "lower") << " is better):\n";
  if (!groups) {
    out << absl::StrFormat("  A %s   B %s   A - B %s (one run each: no interval)\n", Num(xa[0]),
                           Num(xb[0]), Num(d[0]));
    return kExitOk;
  }
  out << absl::StrFormat("  %d seed pair(s)", d.size());
  if (only_a + only_b > 0)
    out << absl::StrFormat(" (%d seed(s) only in A, %d only in B: left out)", only_a, only_b);
  out << absl::StrFormat("\n  A %s   B %s   A - B %s", Num(mean_of(xa)), Num(mean_of(xb)),
                         Num(mean_of(d)));
  if (paired) {
    out << absl::StrFormat(" [%s, %s] (Student-t 95%%, %d df; sd of A - B %s)\n", Num(t.lo),
                           Num(t.hi), d.size() - 1, Num(t.sd));
    out << absl::StrFormat("  Wilcoxon signed-rank, two-sided: p = %s (%s, %d nonzero pairs)\n",
                           Num(w.p), w.exact ? "exact" : "normal approximation", w.nonzero);
    out << absl::StrFormat(
        "  sign by seed: A better in %d of %d untied pairs (%d ties); anytime-valid 95%% "
        "interval for P(A better) [%.3f, %.3f] (Robbins 1970)\n",
        sign.wins(), sign.cs().n(), sign.ties(), q.lo, q.hi);
  } else {
    out << " (fewer than 2 pairs: no interval)\n";
  }
  return kExitOk;
}

}  // namespace mmrl::cli
