// `mmrl export`: a tidy table of a store's runs (one row per run) or trials
// (one row per trial), the configuration flattened into columns
// (runner/config_fields.h), as CSV or JSON lines. Every row is written (never
// sampled); the trials are streamed run by run from the store (one run's
// rows at a time, ResultsReader::ForEachTrial), inside one read transaction
// so the table is one snapshot of the file. The per-run statistics are the
// store's run_summary view (README.md "Views").
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <ostream>
#include <set>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "base/exit_codes.h"
#include "base/flags.h"
#include "client/compare_commands.h"
#include "runner/config.h"
#include "runner/config_fields.h"
#include "server/store/results_reader.h"

namespace mmrl::cli {
namespace {

const std::vector<FlagSpec> kFlags = {
    {"db", "FILE", "results database to read (opened read-only)"},
    {"format", "F", "csv (RFC 4180, a header row) or jsonl (one JSON object a line); default csv"},
    {"level", "L",
     "run (one row per run, every status) or trial (one row per trial of the done "
     "runs); default run"},
    {"sweep", "NAME", "only this sweep's runs (default: every run)"},
    {"out", "FILE", "write here (through a temporary file, renamed when complete); default stdout"},
};

constexpr const char* kHelp =
    R"(usage: mmrl export --db FILE [--format csv|jsonl] [--level run|trial] [--sweep NAME] [--out FILE]

Writes a tidy table of the store: one row per run (--level run: run_id, sweep,
run_key, experiment, agent, seed, trials, status, final_metric, final,
trials_to_criterion, success, then every configuration field) or one row per
trial of the done runs (--level trial: run_id, sweep, run_key, experiment,
agent, seed, the configuration fields, then trial, steps, reward, terminated,
condition, upright_time, and metric_NAME for every named per-trial scalar of
the trial_metrics table, e.g. metric_sigma). Configuration fields are named as
--set names them; enum values are lower case as in sweep files; a field
another agent lacks is empty (CSV) or absent (JSON). final, trials_to_criterion and success are the
store's run_summary view (README.md "Views"); empty when the run is not done or
never reached the criterion. Nothing is sampled; trials are streamed.

options:
)";

int Usage(std::ostream& err, const std::string& message) {
  err << "mmrl export: " << message << "\ntry 'mmrl export --help'\n";
  return kExitUsage;
}

int Failure(std::ostream& err, const std::string& message) {
  err << "mmrl export: " << message << "\n";
  return kExitFailure;
}

enum class Format { kCsv, kJsonl };

// A value of the table: empty (NULL), a number or boolean (JSON bare), or text.
struct Cell {
  enum Kind { kNull, kBare, kText } kind = kNull;
  std::string text;
};
Cell Null() { return {}; }
Cell Bare(std::string s) { return {Cell::kBare, std::move(s)}; }
Cell Text(std::string s) { return {Cell::kText, std::move(s)}; }
Cell Number(std::optional<double> x) {
  if (!x) return Null();
  if (!std::isfinite(*x)) return Null();
  return Bare(runner::ShortestDouble(*x));
}

std::string CsvField(const std::string& s) {
  if (s.find_first_of(",\"\r\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) {
    if (c == '"') q += '"';
    q += c;
  }
  return q + "\"";
}

std::string JsonString(const std::string& s) {
  std::string q = "\"";
  for (unsigned char c : s) {
    if (c == '"' || c == '\\') {
      q += '\\';
      q += static_cast<char>(c);
    } else if (c < 0x20) {
      q += absl::StrFormat("\\u%04x", c);
    } else {
      q += static_cast<char>(c);
    }
  }
  return q + "\"";
}

// Writes rows of a fixed column list; a row is rendered piecewise so that a
// run's columns are rendered once for all its trials.
class TableWriter {
 public:
  TableWriter(Format format, std::ostream& out, std::vector<std::string> columns)
      : format_(format), out_(out), columns_(std::move(columns)) {}

  void Header() {
    if (format_ != Format::kCsv) return;
    std::vector<std::string> names;
    for (const std::string& c : columns_) names.push_back(CsvField(c));
    out_ << absl::StrJoin(names, ",") << "\n";
  }
  // The text of cells for columns [first, first + cells.size()), to be
  // concatenated in column order (each JSON member starts with a comma; Row
  // drops the row's first).
  std::string Render(size_t first, const std::vector<Cell>& cells) const {
    std::string s;
    for (size_t i = 0; i < cells.size(); ++i) {
      const Cell& c = cells[i];
      const size_t col = first + i;
      if (format_ == Format::kCsv) {
        if (col > 0) s += ',';
        if (c.kind != Cell::kNull) s += CsvField(c.text);
      } else {
        if (c.kind == Cell::kNull) continue;  // absent
        absl::StrAppend(&s, ",", JsonString(columns_[col]), ":",
                        c.kind == Cell::kText ? JsonString(c.text) : c.text);
      }
    }
    return s;
  }
  // One row from its rendered pieces, in column order.
  void Row(std::initializer_list<const std::string*> pieces) {
    if (format_ == Format::kJsonl) out_ << '{';
    bool first = true;
    for (const std::string* p : pieces) {
      if (p->empty()) continue;
      // JSON pieces after the first begin with ','; the row's first must not.
      if (format_ == Format::kJsonl && first && (*p)[0] == ',') {
        out_.write(p->data() + 1, static_cast<std::streamsize>(p->size() - 1));
      } else {
        out_ << *p;
      }
      first = false;
    }
    out_ << (format_ == Format::kJsonl ? "}\n" : "\n");
  }

 private:
  Format format_;
  std::ostream& out_;
  std::vector<std::string> columns_;
};

// A run as exported: the summary and its flattened configuration.
struct ExportRun {
  store::RunSummaryRow row;
  std::map<std::string, runner::FlatField> config;  // by column name
};

// The output: stdout, or a temporary file next to --out renamed at Commit().
class Output {
 public:
  explicit Output(std::ostream& stdout_stream) : stream_(&stdout_stream) {}
  absl::Status OpenFile(const std::string& path) {
    path_ = path;
    tmp_ = absl::StrCat(path, ".tmp.", getpid());
    file_.open(tmp_, std::ios::binary | std::ios::trunc);
    if (!file_) return absl::UnavailableError("cannot write '" + tmp_ + "'");
    stream_ = &file_;
    return absl::OkStatus();
  }
  std::ostream& stream() { return *stream_; }
  absl::Status Commit() {
    if (path_.empty()) {
      stream_->flush();
      return *stream_ ? absl::OkStatus() : absl::DataLossError("cannot write to stdout");
    }
    file_.close();
    if (!file_) return absl::DataLossError("cannot write '" + tmp_ + "'");
    std::error_code ec;
    std::filesystem::rename(tmp_, path_, ec);
    if (ec) return absl::DataLossError("cannot write '" + path_ + "': " + ec.message());
    tmp_.clear();
    return absl::OkStatus();
  }
  ~Output() {
    if (!tmp_.empty()) {
      file_.close();
      std::remove(tmp_.c_str());  // an unfinished table is never left behind
    }
  }

 private:
  std::ostream* stream_;
  std::ofstream file_;
  std::string path_, tmp_;
};

}  // namespace

int CmdExport(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err) {
  absl::StatusOr<ParsedArgs> args = ParseArgs(argv, kFlags);
  if (!args.ok()) return Usage(err, std::string(args.status().message()));
  if (args->help) {
    out << kHelp << FlagHelp(kFlags);
    return kExitOk;
  }
  if (!args->positional.empty())
    return Usage(err, "unexpected argument '" + args->positional[0] + "'");
  if (!args->Get("db")) return Usage(err, "--db is required");
  const std::string db = *args->Get("db");
  const std::string format_name = args->Get("format").value_or("csv");
  if (format_name != "csv" && format_name != "jsonl")
    return Usage(err, "unknown --format '" + format_name + "': use csv or jsonl");
  const Format format = format_name == "csv" ? Format::kCsv : Format::kJsonl;
  const std::string level = args->Get("level").value_or("run");
  if (level != "run" && level != "trial")
    return Usage(err, "unknown --level '" + level + "': use run or trial");
  const std::optional<std::string> out_path = args->Get("out");
  if (out_path && out_path->empty()) return Usage(err, "--out must not be empty");
  store::RunFilter filter;
  filter.sweep = args->Get("sweep");

  // A read-only open of a missing file fails; say so plainly.
  if (!std::filesystem::exists(db)) return Usage(err, "no database at '" + db + "'");
  absl::StatusOr<std::unique_ptr<store::ResultsReader>> reader = store::ResultsReader::Open(db);
  if (!reader.ok()) return Usage(err, std::string(reader.status().message()));
  if (absl::Status s = (*reader)->BeginRead(); !s.ok())
    return Failure(err, std::string(s.message()));
  if (filter.sweep) {
    absl::StatusOr<bool> has = (*reader)->HasSweep(*filter.sweep);
    if (!has.ok()) return Failure(err, std::string(has.status().message()));
    if (!*has) {
      absl::StatusOr<std::vector<std::string>> names = (*reader)->SweepNames(std::nullopt);
      return Usage(err, absl::StrCat("no sweep '", *filter.sweep, "' in ", db, "; its sweeps: ",
                                     names.ok() ? absl::StrJoin(*names, ", ") : "?"));
    }
  }
  const auto start = std::chrono::steady_clock::now();

  // Pass 1: the runs (one row each, small) and the union of their
  // configuration fields, in first-seen order: the columns.
  const std::vector<std::string> run_columns = {
      "run_id", "sweep",        "run_key", "experiment",          "agent",  "seed", "trials",
      "status", "final_metric", "final",   "trials_to_criterion", "success"};
  const std::vector<std::string> trial_columns = {"trial",      "steps",     "reward",
                                                  "terminated", "condition", "upright_time"};
  const std::set<std::string> fixed = [&] {
    std::set<std::string> s(run_columns.begin(), run_columns.end());
    s.insert(trial_columns.begin(), trial_columns.end());
    return s;
  }();
  std::vector<ExportRun> runs;
  std::vector<std::string> config_columns;
  std::set<std::string> seen;
  int unparsed = 0;
  absl::Status read = (*reader)->ForEachRunSummary(filter, [&](const store::RunSummaryRow& row) {
    ExportRun& r = runs.emplace_back();
    r.row = row;
    if (level == "trial" && row.status != "done") {
      runs.pop_back();
      return;
    }
    absl::StatusOr<v1::RunSpec> spec = runner::FromJson(row.config_json);
    absl::StatusOr<std::vector<runner::FlatField>> flat =
        spec.ok() ? runner::FlatConfig(*spec) : spec.status();
    if (!flat.ok()) {
      ++unparsed;
      return;
    }
    for (runner::FlatField& f : *flat) {
      // A field named like a fixed column keeps its scope ("env.trial").
      std::string column = fixed.count(f.key) ? f.scope + "." + f.key : f.key;
      if (seen.insert(column).second) config_columns.push_back(column);
      r.config[column] = std::move(f);
    }
  });
  if (!read.ok()) return Failure(err, std::string(read.message()));

  // Trial level: the named per-trial scalars of trial_metrics as columns
  // metric_<name> (empty where a run reports none).
  std::vector<std::string> metrics;
  if (level == "trial") {
    absl::StatusOr<std::vector<std::string>> names = (*reader)->TrialMetricNames(filter.sweep);
    if (!names.ok()) return Failure(err, std::string(names.status().message()));
    metrics = *std::move(names);
  }
  std::vector<std::string> columns =
      level == "run" ? run_columns
                     : std::vector<std::string>(run_columns.begin(), run_columns.begin() + 6);
  const size_t first_config = columns.size();
  columns.insert(columns.end(), config_columns.begin(), config_columns.end());
  const size_t first_trial = columns.size();
  if (level == "trial") columns.insert(columns.end(), trial_columns.begin(), trial_columns.end());
  const size_t first_metric = columns.size();
  for (const std::string& m : metrics) columns.push_back("metric_" + m);

  Output output(out);
  if (out_path) {
    if (absl::Status s = output.OpenFile(*out_path); !s.ok())
      return Failure(err, std::string(s.message()));
  }
  TableWriter table(format, output.stream(), columns);
  table.Header();
  int64_t rows = 0;
  int epoch_runs = 0;  // trial level: done runs recorded as epochs (no trials rows)
  for (const ExportRun& r : runs) {
    const store::RunSummaryRow& s = r.row;
    std::vector<Cell> head = {Bare(std::to_string(s.run_id)),
                              s.sweep.empty() ? Null() : Text(s.sweep),
                              Text(s.run_key),
                              Text(s.experiment),
                              Text(s.agent),
                              Bare(std::to_string(s.seed))};
    if (level == "run") {
      head.push_back(Bare(std::to_string(s.trials)));
      head.push_back(Text(s.status));
      head.push_back(Text(s.final_metric));
      head.push_back(Number(s.final));
      head.push_back(Number(s.trials_to_criterion));
      head.push_back(s.success ? Bare(*s.success ? "true" : "false") : Null());
    }
    std::vector<Cell> config;
    for (const std::string& c : config_columns) {
      auto it = r.config.find(c);
      config.push_back(it == r.config.end() ? Null()
                       : it->second.is_text ? Text(it->second.value)
                                            : Bare(it->second.value));
    }
    const std::string head_text = table.Render(0, head);
    const std::string config_text = table.Render(first_config, config);
    if (level == "run") {
      table.Row({&head_text, &config_text});
      ++rows;
      continue;
    }
    // This run's metrics by trial (one run's worth at a time), then its trials.
    std::map<int, std::vector<Cell>> metric_cells;
    absl::Status metric_read = (*reader)->ForEachTrialMetric(
        s.run_id, metrics, [&](const store::ResultsReader::TrialMetricRow& m) {
          std::vector<Cell>& cells = metric_cells[m.trial];
          if (cells.empty()) cells.resize(metrics.size());
          const size_t i =
              std::lower_bound(metrics.begin(), metrics.end(), m.name) - metrics.begin();
          if (i < metrics.size()) cells[i] = Number(m.value);
        });
    if (!metric_read.ok()) return Failure(err, std::string(metric_read.message()));
    const std::vector<Cell> no_metrics(metrics.size());
    std::string trial_text, metric_text;
    const int64_t rows_before = rows;
    absl::Status trials = (*reader)->ForEachTrial(s.run_id, [&](const store::TrialRow& t) {
      const auto it = metric_cells.find(t.trial());
      metric_text = table.Render(first_metric, it == metric_cells.end() ? no_metrics : it->second);
      trial_text = table.Render(first_trial,
                                {Bare(std::to_string(t.trial())), Bare(std::to_string(t.steps())),
                                 Number(t.reward()), Bare(t.terminated() ? "true" : "false"),
                                 Bare(std::to_string(t.condition())), Number(t.upright())});
      table.Row({&head_text, &config_text, &trial_text, &metric_text});
      ++rows;
    });
    if (!trials.ok()) return Failure(err, std::string(trials.message()));
    if (rows == rows_before) {
      absl::StatusOr<std::vector<store::TrialEpochRow>> epochs = (*reader)->TrialEpochs(s.run_id);
      if (!epochs.ok()) return Failure(err, std::string(epochs.status().message()));
      epoch_runs += epochs->empty() ? 0 : 1;
    }
  }
  if (absl::Status s = (*reader)->EndRead(); !s.ok()) return Failure(err, std::string(s.message()));
  if (absl::Status s = output.Commit(); !s.ok()) return Failure(err, std::string(s.message()));
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  err << absl::StrFormat("mmrl export: %d rows (%d runs, %d columns) -> %s in %.2f s\n", rows,
                         runs.size(), columns.size(), out_path.value_or("stdout"), seconds);
  if (epoch_runs > 0)
    err << absl::StrFormat(
        "mmrl export: %d run(s) recorded as epochs (recording.trials EPOCHS) have no trial rows: "
        "their epochs' sums are in the trial_epochs table (mmrl query)\n",
        epoch_runs);
  if (unparsed > 0)
    err << absl::StrFormat(
        "mmrl export: %d run(s) with a configuration this build cannot read: their "
        "configuration columns are empty\n",
        unparsed);
  return kExitOk;
}

}  // namespace mmrl::cli
