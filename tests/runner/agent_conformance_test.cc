// The conformance suite every registered (experiment, agent) passes, found
// through the registry (runner::KnownExperiments / KnownAgents / MakeRun), so
// a new agent is covered the moment it is registered:
//   - determinism: the same spec and seed give bit-identical trial metrics and
//     snapshots; another seed gives another run;
//   - bad options are rejected with INVALID_ARGUMENT naming the field: a
//     negative learning rate (every eta*), zero modules, NaN in any real
//     parameter of the env or the agent (as a JSON config could carry);
//   - invariants of every trial: responsibilities are probability vectors
//     where there are modules, every metric is finite;
//   - snapshots: every snapshot is of a kind the agent declares, with the
//     declared length, one of each kind per module, in declaration order.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <numeric>
#include <ostream>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/run_result.h"
#include "google/protobuf/descriptor.h"
#include "runner/config.h"
#include "runner/execute.h"
#include "runner/registry.h"

namespace mmrl::runner {
namespace {

using google::protobuf::FieldDescriptor;
using google::protobuf::Message;

// A probability vector sums to 1 up to rounding (a mean over a trial's steps).
constexpr double kSumTol = 1e-12;

struct Pair {
  std::string experiment, agent;
};
void PrintTo(const Pair& p, std::ostream* os) { *os << p.experiment << "/" << p.agent; }

std::vector<Pair> RegisteredPairs() {
  std::vector<Pair> out;
  for (const std::string& e : KnownExperiments()) {
    for (const std::string& a : KnownAgents(e)) out.push_back({e, a});
  }
  return out;
}

// Trials per conformance run: enough for modules to move away from uniform.
int TrialsOf(const std::string& experiment) { return experiment == "hunting" ? 60 : 3; }

class AgentConformanceTest : public ::testing::TestWithParam<Pair> {
 protected:
  v1::RunSpec Spec(uint64_t seed) const {
    absl::StatusOr<v1::RunSpec> spec = NewRunSpec(GetParam().experiment, GetParam().agent);
    EXPECT_TRUE(spec.ok()) << spec.status();
    spec->set_seed(seed);
    spec->set_trials(TrialsOf(GetParam().experiment));
    spec->add_snapshot_trials(1);
    return *spec;
  }
  // The env and agent messages of a spec (the oneofs' set members).
  static std::vector<std::pair<std::string, const Message*>> Messages(const v1::RunSpec& spec) {
    const auto* r = spec.GetReflection();
    const auto* d = spec.GetDescriptor();
    return {
        {"env", &r->GetMessage(spec, r->GetOneofFieldDescriptor(spec, d->FindOneofByName("env")))},
        {"agent", &r->GetMessage(
                      spec, r->GetOneofFieldDescriptor(spec, d->FindOneofByName("agent_config")))}};
  }
};

bool BitEqual(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
bool BitEqual(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}
bool BitEqual(const std::vector<NamedValue>& a, const std::vector<NamedValue>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (std::strcmp(a[i].name, b[i].name) != 0 || !BitEqual(a[i].value, b[i].value)) return false;
  }
  return true;
}

void ExpectBitIdentical(const RunResult& a, const RunResult& b) {
  ASSERT_EQ(a.trials.size(), b.trials.size());
  for (size_t k = 0; k < a.trials.size(); ++k) {
    const TrialMetrics &x = a.trials[k], &y = b.trials[k];
    SCOPED_TRACE("trial " + std::to_string(k + 1));
    EXPECT_EQ(x.trial, y.trial);
    EXPECT_EQ(x.steps, y.steps);
    EXPECT_TRUE(BitEqual(x.reward, y.reward));
    EXPECT_EQ(x.terminated, y.terminated);
    EXPECT_EQ(x.condition, y.condition);
    EXPECT_TRUE(BitEqual(x.responsibility, y.responsibility));
    EXPECT_TRUE(BitEqual(x.likelihood, y.likelihood));
    EXPECT_TRUE(BitEqual(x.scalars, y.scalars));
    ASSERT_EQ(x.module_scalars.size(), y.module_scalars.size());
    for (size_t i = 0; i < x.module_scalars.size(); ++i) {
      EXPECT_TRUE(BitEqual(x.module_scalars[i], y.module_scalars[i])) << "module " << i;
    }
  }
  ASSERT_EQ(a.snapshots.size(), b.snapshots.size());
  for (size_t k = 0; k < a.snapshots.size(); ++k) {
    EXPECT_EQ(a.snapshots[k].kind, b.snapshots[k].kind);
    EXPECT_TRUE(BitEqual(a.snapshots[k].values, b.snapshots[k].values)) << "snapshot " << k;
  }
}

TEST_P(AgentConformanceTest, SameSeedIsBitIdenticalOtherSeedDiffers) {
  absl::StatusOr<RunResult> a = ExecuteRun(Spec(1));
  absl::StatusOr<RunResult> b = ExecuteRun(Spec(1));
  absl::StatusOr<RunResult> c = ExecuteRun(Spec(2));
  ASSERT_TRUE(a.ok() && b.ok() && c.ok()) << a.status() << b.status() << c.status();
  ExpectBitIdentical(*a, *b);
  int differ = 0;
  for (size_t k = 0; k < a->trials.size(); ++k) {
    differ += !BitEqual(a->trials[k].reward, c->trials[k].reward) ||
              a->trials[k].condition != c->trials[k].condition;
  }
  EXPECT_GT(differ, 0) << "seeds 1 and 2 gave the same run";
}

bool IsLearningRate(const std::string& name) {
  return name == "eta" || name.rfind("eta_", 0) == 0 ||
         (name.size() > 4 && name.compare(name.size() - 4, 4, "_eta") == 0);
}

// Resolve rejects `spec` with INVALID_ARGUMENT naming `scope: field`.
void ExpectRejected(v1::RunSpec spec, const std::string& scope, const std::string& field,
                    const std::string& what) {
  const absl::Status s = Resolve(&spec);
  EXPECT_TRUE(absl::IsInvalidArgument(s)) << what << ": " << s;
  EXPECT_NE(s.message().find(scope + ": " + field + " "), std::string::npos)
      << what << ": the message does not name the field: " << s.message();
}

TEST_P(AgentConformanceTest, RejectsBadOptionsNamingTheField) {
  const v1::RunSpec base = Spec(1);
  for (const auto& [scope, message] : Messages(base)) {
    const auto* d = message->GetDescriptor();
    for (int i = 0; i < d->field_count(); ++i) {
      const FieldDescriptor* f = d->field(i);
      const std::string key = scope + "." + f->name();
      if (f->name() == "modules") {
        for (const char* bad : {"0", "-1"}) {
          v1::RunSpec spec = base;
          ASSERT_TRUE(ApplyOverride(&spec, key, bad).ok());
          ExpectRejected(spec, scope, f->name(), key + "=" + bad);
        }
      }
      if (f->cpp_type() != FieldDescriptor::CPPTYPE_DOUBLE) continue;
      if (IsLearningRate(f->name())) {
        v1::RunSpec spec = base;
        ASSERT_TRUE(ApplyOverride(&spec, key, "-1").ok());
        ExpectRejected(spec, scope, f->name(), key + "=-1");
      }
      // NaN cannot come from an override (the parser refuses it), but a JSON
      // config can carry it.
      v1::RunSpec spec = base;
      const auto* r = spec.GetReflection();
      Message* m = r->MutableMessage(
          &spec, r->GetOneofFieldDescriptor(spec, spec.GetDescriptor()->FindOneofByName(
                                                      scope == "env" ? "env" : "agent_config")));
      m->GetReflection()->SetDouble(m, f, std::numeric_limits<double>::quiet_NaN());
      ExpectRejected(spec, scope, f->name(), key + "=NaN");
    }
  }
}

TEST_P(AgentConformanceTest, TrialsKeepInvariants) {
  v1::RunSpec spec = Spec(3);
  ASSERT_TRUE(Resolve(&spec).ok());
  absl::StatusOr<std::unique_ptr<mmrl::Run>> run = MakeRun(spec);
  ASSERT_TRUE(run.ok()) << run.status();
  const int n = (*run)->num_modules();
  ASSERT_GE(n, 0);
  TrialMetrics m;
  for (int k = 0; k < spec.trials(); ++k) {
    (*run)->RunTrial(&m);
    SCOPED_TRACE("trial " + std::to_string(k + 1));
    ASSERT_EQ(m.trial, k + 1);
    ASSERT_EQ((*run)->trials_done(), k + 1);
    EXPECT_GE(m.steps, 0);
    EXPECT_GE(m.condition, 0);
    EXPECT_TRUE(std::isfinite(m.reward)) << m.reward;
    ASSERT_EQ(static_cast<int>(m.responsibility.size()), n);
    if (n > 0) {
      EXPECT_NEAR(std::accumulate(m.responsibility.begin(), m.responsibility.end(), 0.0), 1.0,
                  kSumTol);
      for (double l : m.responsibility) {
        EXPECT_GE(l, 0.0);
        EXPECT_LE(l, 1.0);
      }
    }
    EXPECT_TRUE(m.likelihood.empty() || static_cast<int>(m.likelihood.size()) == n);
    for (double l : m.likelihood) {
      EXPECT_GE(l, 0.0);
      EXPECT_LE(l, 1.0);
    }
    for (const NamedValue& v : m.scalars) EXPECT_TRUE(std::isfinite(v.value)) << v.name;
    EXPECT_TRUE(m.module_scalars.empty() || static_cast<int>(m.module_scalars.size()) == n);
    for (const auto& values : m.module_scalars) {
      for (const NamedValue& v : values) EXPECT_TRUE(std::isfinite(v.value)) << v.name;
    }
    EXPECT_TRUE(m.trace.empty()) << "a trace nobody asked for";
  }
}

TEST_P(AgentConformanceTest, SnapshotsAreOfTheDeclaredKindsAndLengths) {
  v1::RunSpec spec = Spec(4);
  ASSERT_TRUE(Resolve(&spec).ok());
  absl::StatusOr<std::unique_ptr<mmrl::Run>> run = MakeRun(spec);
  ASSERT_TRUE(run.ok()) << run.status();
  const std::vector<SnapshotKind> kinds = (*run)->snapshot_kinds();
  std::set<std::string> names;
  for (const SnapshotKind& k : kinds) {
    EXPECT_TRUE(names.insert(k.kind).second) << "kind '" << k.kind << "' declared twice";
    EXPECT_GT(k.length, 0) << k.kind;
    EXPECT_GT(std::strlen(k.layout), 0u) << "kind '" << k.kind << "' has no documented layout";
  }
  TrialMetrics m;
  const int modules = std::max((*run)->num_modules(), 1);
  for (int k = 1; k <= 2; ++k) {
    (*run)->RunTrial(&m);
    std::vector<ModuleSnapshot> snaps;
    (*run)->Snapshot(&snaps);
    ASSERT_EQ(snaps.size(), static_cast<size_t>(modules) * kinds.size());
    size_t next = 0;
    for (int i = 0; i < modules; ++i) {
      for (const SnapshotKind& kind : kinds) {
        const ModuleSnapshot& s = snaps[next++];
        EXPECT_EQ(s.kind, kind.kind) << "module " << i;
        EXPECT_EQ(s.module, i);
        EXPECT_EQ(s.trial, k);
        ASSERT_EQ(static_cast<int>(s.values.size()), kind.length) << s.kind;
        for (double v : s.values) EXPECT_TRUE(std::isfinite(v)) << s.kind << " module " << i;
      }
    }
  }
  // ExecuteRun's snapshots (snapshot_trials and the last trial) are the same kinds.
  absl::StatusOr<RunResult> result = ExecuteRun(spec);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->snapshots.size(), 2 * static_cast<size_t>(modules) * kinds.size());
  for (const ModuleSnapshot& s : result->snapshots) EXPECT_TRUE(names.count(s.kind)) << s.kind;
}

std::string PairName(const ::testing::TestParamInfo<Pair>& info) {
  std::string name = info.param.experiment + "_" + info.param.agent;
  for (char& c : name) {
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  }
  return name;
}

INSTANTIATE_TEST_SUITE_P(Registry, AgentConformanceTest, ::testing::ValuesIn(RegisteredPairs()),
                         PairName);

}  // namespace
}  // namespace mmrl::runner
