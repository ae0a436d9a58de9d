#include "server/farm/codec.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <limits>
#include <type_traits>

#include "absl/strings/str_cat.h"
#include "core/util/check.h"

namespace mmrl::farm {
namespace {

template <typename T>
bool FromDouble(double v, T* out) {
  if constexpr (std::is_same_v<T, bool>) {
    if (v != 0 && v != 1) return false;
    *out = v == 1;
  } else if constexpr (std::is_integral_v<T>) {
    if (!(v == std::floor(v)) || v < static_cast<double>(std::numeric_limits<T>::min()) ||
        v > static_cast<double>(std::numeric_limits<T>::max())) {
      return false;
    }
    *out = static_cast<T>(v);
  } else {
    static_assert(std::is_same_v<T, double>, "scalar trial fields are int, bool or double");
    *out = v;
  }
  return true;
}

bool SameNames(const std::vector<NamedValue>& a, const std::vector<NamedValue>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (std::strcmp(a[i].name, b[i].name) != 0) return false;
  }
  return true;
}

void EncodeNamed(std::span<const TrialMetrics> trials, v1::RunMetrics* out) {
  out->clear_named_scalars();
  out->clear_named_module_scalars();
  out->clear_traces();
  if (trials.empty()) return;
  const std::vector<NamedValue>& names = trials.front().scalars;
  for (size_t j = 0; j < names.size(); ++j) {
    v1::NamedColumn* column = out->add_named_scalars();
    column->set_name(names[j].name);
    column->mutable_values()->Reserve(static_cast<int>(trials.size()));
    for (const TrialMetrics& t : trials) {
      MMRL_CHECK(SameNames(t.scalars, names), "trial " + std::to_string(t.trial) +
                                                  ": named scalars differ from the batch's first");
      column->add_values(t.scalars[j].value);
    }
  }
  const std::vector<NamedValue>* module_names = nullptr;
  for (const TrialMetrics& t : trials) {
    if (!t.module_scalars.empty()) {
      module_names = &t.module_scalars.front();
      break;
    }
  }
  if (module_names != nullptr) {
    for (size_t j = 0; j < module_names->size(); ++j) {
      v1::NamedModuleColumn* column = out->add_named_module_scalars();
      column->set_name((*module_names)[j].name);
      for (const TrialMetrics& t : trials) {
        column->add_counts(static_cast<uint32_t>(t.module_scalars.size()));
        for (const std::vector<NamedValue>& m : t.module_scalars) {
          MMRL_CHECK(SameNames(m, *module_names), "trial " + std::to_string(t.trial) +
                                                      ": module scalars differ between modules");
          column->add_values(m[j].value);
        }
      }
    }
  }
  for (const TrialMetrics& t : trials) {
    if (t.trace_columns.empty()) continue;
    v1::Trace* trace = out->add_traces();
    trace->set_trial(t.trial);
    for (const char* c : t.trace_columns) trace->add_columns(c);
    trace->mutable_values()->Assign(t.trace.begin(), t.trace.end());
  }
}

absl::Status DecodeNamed(const v1::RunMetrics& in, NameTable* names,
                         std::vector<TrialMetrics>* decoded) {
  const int n = static_cast<int>(decoded->size());
  if (in.named_scalars_size() > kMaxNamedColumns ||
      in.named_module_scalars_size() > kMaxNamedColumns) {
    return absl::InvalidArgumentError(
        absl::StrCat("more than ", kMaxNamedColumns, " named columns"));
  }
  for (const v1::NamedColumn& column : in.named_scalars()) {
    absl::StatusOr<const char*> name = names->Intern(column.name());
    if (!name.ok()) return name.status();
    if (column.values_size() != n) {
      return absl::InvalidArgumentError(absl::StrCat("named column '", column.name(), "' has ",
                                                     column.values_size(), " values for ", n,
                                                     " trials"));
    }
    for (int i = 0; i < n; ++i) (*decoded)[i].scalars.push_back({*name, column.values(i)});
  }
  for (const v1::NamedModuleColumn& column : in.named_module_scalars()) {
    absl::StatusOr<const char*> name = names->Intern(column.name());
    if (!name.ok()) return name.status();
    if (column.counts_size() != n) {
      return absl::InvalidArgumentError(absl::StrCat("named module column '", column.name(),
                                                     "' has ", column.counts_size(), " counts for ",
                                                     n, " trials"));
    }
    int64_t total = 0;
    for (uint32_t k : column.counts()) {
      if (k > static_cast<uint32_t>(kMaxModules)) {
        return absl::InvalidArgumentError(absl::StrCat("module count ", k, " exceeds the limit"));
      }
      total += k;
    }
    if (total != column.values_size()) {
      return absl::InvalidArgumentError(absl::StrCat("named module column '", column.name(),
                                                     "': counts sum to ", total, " but it has ",
                                                     column.values_size(), " values"));
    }
    int offset = 0;
    for (int i = 0; i < n; ++i) {
      std::vector<std::vector<NamedValue>>& modules = (*decoded)[i].module_scalars;
      const int k = static_cast<int>(column.counts(i));
      if (modules.empty()) modules.resize(k);
      if (static_cast<int>(modules.size()) != k) {
        return absl::InvalidArgumentError(absl::StrCat("trial ", (*decoded)[i].trial,
                                                       ": named module columns disagree on the "
                                                       "number of modules"));
      }
      for (int m = 0; m < k; ++m) modules[m].push_back({*name, column.values(offset + m)});
      offset += k;
    }
  }
  for (const v1::Trace& trace : in.traces()) {
    const int index = trace.trial() - in.first_trial();
    if (index < 0 || index >= n) {
      return absl::InvalidArgumentError(
          absl::StrCat("trace of trial ", trace.trial(), " is outside the batch"));
    }
    if (trace.columns_size() < 1 || trace.columns_size() > kMaxNamedColumns ||
        trace.values_size() > kMaxTraceValues || trace.values_size() % trace.columns_size() != 0) {
      return absl::InvalidArgumentError(absl::StrCat("trace of trial ", trace.trial(), ": ",
                                                     trace.columns_size(), " columns and ",
                                                     trace.values_size(), " values"));
    }
    TrialMetrics& t = (*decoded)[index];
    if (!t.trace_columns.empty()) {
      return absl::InvalidArgumentError(absl::StrCat("two traces for trial ", trace.trial()));
    }
    for (const std::string& c : trace.columns()) {
      absl::StatusOr<const char*> name = names->Intern(c);
      if (!name.ok()) return name.status();
      t.trace_columns.push_back(*name);
    }
    t.trace.assign(trace.values().begin(), trace.values().end());
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<const char*> NameTable::Intern(std::string_view name) {
  const bool valid =
      !name.empty() && name.size() <= 64 && std::all_of(name.begin(), name.end(), [](char c) {
        return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.' || c == '-';
      });
  if (!valid) {
    return absl::InvalidArgumentError(absl::StrCat(
        "invalid metric name '", std::string(name.substr(0, 64)), "' (1 to 64 of [A-Za-z0-9_.-])"));
  }
  std::lock_guard<std::mutex> lock(mu_);
  auto it = names_.find(name);
  if (it == names_.end()) {
    if (names_.size() >= max_names_) {
      return absl::ResourceExhaustedError(
          absl::StrCat("more than ", max_names_, " distinct metric names in one run"));
    }
    it = names_.emplace(name).first;
  }
  return it->c_str();
}

size_t NameTable::size() const {
  std::lock_guard<std::mutex> lock(mu_);
  return names_.size();
}

const std::vector<std::string>& TrialScalarFields() {
#define MMRL_FIELD_NAME_(m) #m,
  static const std::vector<std::string> names = {MMRL_TRIAL_SCALAR_FIELDS(MMRL_FIELD_NAME_)};
  return names;
}

const std::vector<std::string>& TrialModuleFields() {
  static const std::vector<std::string> names = {MMRL_TRIAL_MODULE_FIELDS(MMRL_FIELD_NAME_)};
#undef MMRL_FIELD_NAME_
  return names;
}

void EncodeTrials(std::span<const TrialMetrics> trials, v1::RunMetrics* out) {
  out->set_first_trial(trials.empty() ? 0 : trials.front().trial);
  out->set_num_trials(static_cast<int>(trials.size()));
  out->clear_scalars();
  out->clear_modules();
#define MMRL_ENCODE_SCALAR_(m)                                                  \
  {                                                                             \
    auto* values = out->add_scalars()->mutable_values();                        \
    values->Reserve(static_cast<int>(trials.size()));                           \
    for (const TrialMetrics& t : trials) values->Add(static_cast<double>(t.m)); \
  }
  MMRL_TRIAL_SCALAR_FIELDS(MMRL_ENCODE_SCALAR_)
#undef MMRL_ENCODE_SCALAR_
#define MMRL_ENCODE_MODULE_(m)                                          \
  {                                                                     \
    v1::ModuleColumn* column = out->add_modules();                      \
    column->mutable_counts()->Reserve(static_cast<int>(trials.size())); \
    for (const TrialMetrics& t : trials) {                              \
      column->add_counts(static_cast<uint32_t>(t.m.size()));            \
      column->mutable_values()->Add(t.m.begin(), t.m.end());            \
    }                                                                   \
  }
  MMRL_TRIAL_MODULE_FIELDS(MMRL_ENCODE_MODULE_)
#undef MMRL_ENCODE_MODULE_
  EncodeNamed(trials, out);
}

const std::vector<std::string>& TrialEpochFields() {
#define MMRL_EPOCH_FIELD_NAME_(m) #m,
  static const std::vector<std::string> names = {MMRL_TRIAL_EPOCH_FIELDS(MMRL_EPOCH_FIELD_NAME_)};
#undef MMRL_EPOCH_FIELD_NAME_
  return names;
}

void EncodeEpochs(std::span<const TrialEpoch> epochs, v1::RunMetrics* out) {
  out->clear_epochs();
  if (epochs.empty()) return;
#define MMRL_ENCODE_EPOCH_(m)                                                 \
  {                                                                           \
    auto* values = out->add_epochs()->mutable_values();                       \
    values->Reserve(static_cast<int>(epochs.size()));                         \
    for (const TrialEpoch& e : epochs) values->Add(static_cast<double>(e.m)); \
  }
  MMRL_TRIAL_EPOCH_FIELDS(MMRL_ENCODE_EPOCH_)
#undef MMRL_ENCODE_EPOCH_
}

absl::Status DecodeEpochs(const v1::RunMetrics& in, std::vector<TrialEpoch>* out) {
  if (in.epochs_size() == 0) return absl::OkStatus();
  const size_t fields = TrialEpochFields().size();
  if (static_cast<size_t>(in.epochs_size()) != fields) {
    return absl::InvalidArgumentError(
        absl::StrCat("expected ", fields, " epoch columns, got ", in.epochs_size()));
  }
  if (in.num_trials() == 0) {
    return absl::InvalidArgumentError("epochs travel with the run's last trial, got no trials");
  }
  const int n = in.epochs(0).values_size();
  if (n < 1 || n > kMaxTrialsPerMessage) {
    return absl::InvalidArgumentError(
        absl::StrCat("epoch rows must be in [1, ", kMaxTrialsPerMessage, "], got ", n));
  }
  for (size_t c = 0; c < fields; ++c) {
    if (in.epochs(static_cast<int>(c)).values_size() != n) {
      return absl::InvalidArgumentError(
          absl::StrCat("epoch column '", TrialEpochFields()[c], "' has ",
                       in.epochs(static_cast<int>(c)).values_size(), " values for ", n, " epochs"));
    }
  }
  std::vector<TrialEpoch> decoded(static_cast<size_t>(n));
  int column_index = 0;
  // An integer member takes only an integral value within its type's range
  // (the carrier of doubles is exact below 2^53); a double takes any.
#define MMRL_DECODE_EPOCH_(m)                                                                \
  {                                                                                          \
    const v1::Column& column = in.epochs(column_index++);                                    \
    using T = decltype(TrialEpoch::m);                                                       \
    for (int i = 0; i < n; ++i) {                                                            \
      const double v = column.values(i);                                                     \
      if constexpr (std::is_integral_v<T>) {                                                 \
        if (!(v == std::floor(v)) || std::fabs(v) > static_cast<double>(1LL << 53) ||        \
            v < static_cast<double>(std::numeric_limits<T>::min()) ||                        \
            v > static_cast<double>(std::numeric_limits<T>::max())) {                        \
          return absl::InvalidArgumentError(                                                 \
              absl::StrCat("epoch ", i, ": " #m " ", v, " is not an integer of its range")); \
        }                                                                                    \
        decoded[static_cast<size_t>(i)].m = static_cast<T>(v);                               \
      } else {                                                                               \
        decoded[static_cast<size_t>(i)].m = v;                                               \
      }                                                                                      \
    }                                                                                        \
  }
  MMRL_TRIAL_EPOCH_FIELDS(MMRL_DECODE_EPOCH_)
#undef MMRL_DECODE_EPOCH_
  out->insert(out->end(), decoded.begin(), decoded.end());
  return absl::OkStatus();
}

void EncodeSnapshot(const ModuleSnapshot& snapshot, v1::Snapshot* out) {
  out->set_trial(snapshot.trial);
  out->set_module(snapshot.module);
  out->set_kind(snapshot.kind);
  out->mutable_values()->Assign(snapshot.values.begin(), snapshot.values.end());
}

absl::Status DecodeTrials(const v1::RunMetrics& in, NameTable* names,
                          std::vector<TrialMetrics>* out) {
  const int n = in.num_trials();
  if (n < 0 || n > kMaxTrialsPerMessage) {
    return absl::InvalidArgumentError(
        absl::StrCat("num_trials must be in [0, ", kMaxTrialsPerMessage, "], got ", n));
  }
  if (n == 0) {  // a message of snapshots only
    if (in.scalars_size() != 0 || in.modules_size() != 0 || in.named_scalars_size() != 0 ||
        in.named_module_scalars_size() != 0 || in.traces_size() != 0) {
      return absl::InvalidArgumentError("num_trials is 0 but columns are present");
    }
    return absl::OkStatus();
  }
  if (in.first_trial() < 1 || in.first_trial() > std::numeric_limits<int>::max() - n) {
    return absl::InvalidArgumentError(
        absl::StrCat("first_trial must be >= 1, got ", in.first_trial()));
  }
  const size_t scalars = TrialScalarFields().size();
  const size_t modules = TrialModuleFields().size();
  if (static_cast<size_t>(in.scalars_size()) != scalars ||
      static_cast<size_t>(in.modules_size()) != modules) {
    return absl::InvalidArgumentError(absl::StrCat("expected ", scalars, " scalar and ", modules,
                                                   " module columns, got ", in.scalars_size(),
                                                   " and ", in.modules_size()));
  }
  for (size_t c = 0; c < scalars; ++c) {
    if (in.scalars(static_cast<int>(c)).values_size() != n) {
      return absl::InvalidArgumentError(absl::StrCat(
          "scalar column '", TrialScalarFields()[c], "' has ",
          in.scalars(static_cast<int>(c)).values_size(), " values for ", n, " trials"));
    }
  }
  for (size_t c = 0; c < modules; ++c) {
    const v1::ModuleColumn& column = in.modules(static_cast<int>(c));
    if (column.counts_size() != n) {
      return absl::InvalidArgumentError(absl::StrCat("module column '", TrialModuleFields()[c],
                                                     "' has ", column.counts_size(), " counts for ",
                                                     n, " trials"));
    }
    int64_t total = 0;
    for (uint32_t k : column.counts()) {
      if (k > static_cast<uint32_t>(kMaxModules)) {
        return absl::InvalidArgumentError(
            absl::StrCat("module count ", k, " exceeds the limit ", kMaxModules));
      }
      total += k;
    }
    if (total != column.values_size()) {
      return absl::InvalidArgumentError(absl::StrCat("module column '", TrialModuleFields()[c],
                                                     "': counts sum to ", total, " but it has ",
                                                     column.values_size(), " values"));
    }
  }

  std::vector<TrialMetrics> decoded(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) decoded[static_cast<size_t>(i)].trial = in.first_trial() + i;
  int column_index = 0;
#define MMRL_DECODE_SCALAR_(m)                                                         \
  {                                                                                    \
    const v1::Column& column = in.scalars(column_index++);                             \
    for (int i = 0; i < n; ++i) {                                                      \
      if (!FromDouble(column.values(i), &decoded[static_cast<size_t>(i)].m)) {         \
        return absl::InvalidArgumentError(                                             \
            absl::StrCat("trial ", in.first_trial() + i, ": value ", column.values(i), \
                         " of '" #m "' does not fit the field's type"));               \
      }                                                                                \
    }                                                                                  \
  }
  MMRL_TRIAL_SCALAR_FIELDS(MMRL_DECODE_SCALAR_)
#undef MMRL_DECODE_SCALAR_
  column_index = 0;
#define MMRL_DECODE_MODULE_(m)                                                        \
  {                                                                                   \
    const v1::ModuleColumn& column = in.modules(column_index++);                      \
    int offset = 0;                                                                   \
    for (int i = 0; i < n; ++i) {                                                     \
      const int k = static_cast<int>(column.counts(i));                               \
      decoded[static_cast<size_t>(i)].m.assign(column.values().begin() + offset,      \
                                               column.values().begin() + offset + k); \
      offset += k;                                                                    \
    }                                                                                 \
  }
  MMRL_TRIAL_MODULE_FIELDS(MMRL_DECODE_MODULE_)
#undef MMRL_DECODE_MODULE_
  if (absl::Status s = DecodeNamed(in, names, &decoded); !s.ok()) return s;
  if (out->empty()) {
    *out = std::move(decoded);
  } else {
    out->insert(out->end(), std::make_move_iterator(decoded.begin()),
                std::make_move_iterator(decoded.end()));
  }
  return absl::OkStatus();
}

absl::Status DecodeSnapshot(const v1::Snapshot& in, ModuleSnapshot* out) {
  if (in.trial() < 1 || in.module() < 0 || in.module() >= kMaxModules || in.kind().empty() ||
      in.kind().size() > 64 || in.values_size() > kMaxSnapshotValues) {
    return absl::InvalidArgumentError(
        absl::StrCat("invalid snapshot (trial ", in.trial(), ", module ", in.module(), ", kind of ",
                     in.kind().size(), " bytes, ", in.values_size(), " values)"));
  }
  out->trial = in.trial();
  out->module = in.module();
  out->kind = in.kind();
  out->values.assign(in.values().begin(), in.values().end());
  return absl::OkStatus();
}

int64_t BufferedBytes(std::span<const TrialMetrics> trials,
                      std::span<const ModuleSnapshot> snapshots,
                      std::span<const TrialEpoch> epochs) {
  constexpr int64_t kDouble = sizeof(double);
  int64_t bytes = static_cast<int64_t>(sizeof(TrialEpoch) * epochs.size());
  for (const TrialMetrics& t : trials) {
    bytes += static_cast<int64_t>(sizeof(TrialMetrics));
#define MMRL_MODULE_BYTES_(m) bytes += kDouble * static_cast<int64_t>(t.m.size());
    MMRL_TRIAL_MODULE_FIELDS(MMRL_MODULE_BYTES_)
#undef MMRL_MODULE_BYTES_
    bytes += static_cast<int64_t>(sizeof(NamedValue) * t.scalars.size());
    for (const std::vector<NamedValue>& m : t.module_scalars) {
      bytes +=
          static_cast<int64_t>(sizeof(std::vector<NamedValue>) + sizeof(NamedValue) * m.size());
    }
    bytes += static_cast<int64_t>(sizeof(const char*) * t.trace_columns.size());
    bytes += kDouble * static_cast<int64_t>(t.trace.size());
  }
  for (const ModuleSnapshot& s : snapshots) {
    bytes += static_cast<int64_t>(sizeof(ModuleSnapshot) + s.kind.size());
    bytes += kDouble * static_cast<int64_t>(s.values.size());
  }
  return bytes;
}

int64_t BufferedBytes(const v1::RunMetrics& in) {
  constexpr int64_t kDouble = sizeof(double);
  int64_t bytes = static_cast<int64_t>(sizeof(TrialMetrics)) * std::max(in.num_trials(), 0);
  for (const v1::ModuleColumn& c : in.modules()) bytes += kDouble * c.values_size();
  for (const v1::NamedColumn& c : in.named_scalars()) {
    bytes += static_cast<int64_t>(sizeof(NamedValue)) * c.values_size();
  }
  for (const v1::NamedModuleColumn& c : in.named_module_scalars()) {
    bytes += static_cast<int64_t>(sizeof(NamedValue)) * c.values_size();
  }
  if (in.named_module_scalars_size() > 0) {  // the rows, made once per trial and module
    int64_t rows = 0;
    for (uint32_t k : in.named_module_scalars(0).counts()) rows += k;
    bytes += static_cast<int64_t>(sizeof(std::vector<NamedValue>)) * rows;
  }
  for (const v1::Trace& t : in.traces()) {
    bytes +=
        static_cast<int64_t>(sizeof(const char*)) * t.columns_size() + kDouble * t.values_size();
  }
  for (const v1::Snapshot& s : in.snapshots()) {
    bytes +=
        static_cast<int64_t>(sizeof(ModuleSnapshot) + s.kind().size()) + kDouble * s.values_size();
  }
  if (in.epochs_size() > 0) {
    bytes += static_cast<int64_t>(sizeof(TrialEpoch)) * in.epochs(0).values_size();
  }
  return bytes;
}

// The string fields of WorkerBuild and ProcessProvenance, side by side (not
// formatted: clang-format's layout of this list changes from run to run).
// clang-format off
#define MMRL_BUILD_STRINGS(X) \
  X(version) X(git_commit) X(diff_hash) X(compiler) X(flags) X(eigen) X(tbb) X(protobuf) \
  X(grpc) X(sqlite) X(fingerprint) X(host)
// clang-format on

void EncodeBuild(const ProcessProvenance& process, v1::WorkerBuild* out) {
#define MMRL_ENCODE(f) out->set_##f(process.f);
  MMRL_BUILD_STRINGS(MMRL_ENCODE)
#undef MMRL_ENCODE
  out->set_git_dirty(process.git_dirty);
  out->set_pid(process.pid);
}

absl::StatusOr<std::shared_ptr<const ProcessProvenance>> DecodeBuild(const v1::WorkerBuild& in) {
  auto out = std::make_shared<ProcessProvenance>();
#define MMRL_DECODE(f)                                                                          \
  if (in.f().size() > kMaxBuildFieldBytes) {                                                    \
    return absl::InvalidArgumentError(absl::StrCat("build." #f " is ", in.f().size(),           \
                                                   " bytes, more than ", kMaxBuildFieldBytes)); \
  }                                                                                             \
  out->f = in.f();
  MMRL_BUILD_STRINGS(MMRL_DECODE)
#undef MMRL_DECODE
  if (in.pid() < 0) return absl::InvalidArgumentError(absl::StrCat("build.pid is ", in.pid()));
  out->git_dirty = in.git_dirty();
  out->pid = in.pid();
  return std::shared_ptr<const ProcessProvenance>(std::move(out));
}
#undef MMRL_BUILD_STRINGS

}  // namespace mmrl::farm
