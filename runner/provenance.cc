#include "runner/provenance.h"

#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <iostream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "base/build_info.h"
#include "base/fnv1a.h"
#include "runner/config.h"
#include "runner/registry.h"

// The test seam of the version fence: a binary that defines this function
// (only the test worker mmrl-worker-test-numerics, from
// tests/integration/test_numerics_salt.cc, compiled with the CMake test option
// MMRL_TEST_FINGERPRINT_SALT) mixes its text into the fingerprint, so that it
// reports other numerics. Every other binary leaves it undefined (null).
extern "C" const char* MmrlTestFingerprintSalt() __attribute__((weak));

namespace mmrl::runner {
namespace {

void HashTrial(const TrialMetrics& m, Fnv1a* h) {
  h->U64(static_cast<uint64_t>(m.trial));
  h->U64(static_cast<uint64_t>(m.steps));
  h->Double(m.reward);
  h->U64(m.terminated ? 1 : 0);
  h->U64(static_cast<uint64_t>(m.condition));
  for (double v : m.responsibility) h->Double(v);
  for (double v : m.likelihood) h->Double(v);
  for (const NamedValue& v : m.scalars) {
    h->Text(v.name);
    h->Double(v.value);
  }
  for (const auto& module : m.module_scalars) {
    for (const NamedValue& v : module) {
      h->Text(v.name);
      h->Double(v.value);
    }
  }
}

struct Fingerprint {
  std::string hex;
  double seconds = 0;
};

const Fingerprint& Compute() {
  static const Fingerprint* const fp = [] {
    const auto start = std::chrono::steady_clock::now();
    Fnv1a h;
    for (const std::string& experiment : KnownExperiments()) {
      for (const std::string& agent : KnownAgents(experiment)) {
        h.Text(experiment);
        h.Text(agent);
        // The canonical run: the agent's default configuration, seed 1.
        absl::StatusOr<v1::RunSpec> spec = NewRunSpec(experiment, agent);
        absl::Status status = spec.status();
        if (spec.ok()) {
          spec->set_seed(1);
          spec->set_trials(FingerprintTrials(experiment));
          status = Resolve(&*spec);
        }
        absl::StatusOr<std::unique_ptr<Run>> run =
            status.ok() ? MakeRun(*spec) : absl::StatusOr<std::unique_ptr<Run>>(status);
        if (!run.ok()) {  // a registry bug: every default configuration must run
          std::cerr << "mmrl: the canonical run of " << experiment << "/" << agent
                    << " does not build: " << run.status() << "\n";
          std::abort();
        }
        TrialMetrics m;
        for (int t = 0; t < FingerprintTrials(experiment); ++t) {
          m = TrialMetrics();
          (*run)->RunTrial(&m);
          HashTrial(m, &h);
        }
      }
    }
    if (MmrlTestFingerprintSalt != nullptr) h.Text(MmrlTestFingerprintSalt());
    auto* out = new Fingerprint;
    out->hex = h.Hex();
    out->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return out;
  }();
  return *fp;
}

}  // namespace

const std::string& NumericsFingerprint() { return Compute().hex; }

double NumericsFingerprintSeconds() { return Compute().seconds; }

std::shared_ptr<const ProcessProvenance> ThisProcess() {
  static const std::shared_ptr<const ProcessProvenance> process = [] {
    const base::BuildInfo& b = base::GetBuildInfo();
    auto p = std::make_shared<ProcessProvenance>();
    p->version = b.version;
    p->git_commit = b.git_commit;
    p->git_dirty = b.git_dirty;
    p->diff_hash = b.diff_hash;
    p->compiler = b.compiler;
    p->flags = b.flags;
    p->eigen = b.eigen;
    p->tbb = b.tbb;
    p->protobuf = b.protobuf;
    p->grpc = b.grpc;
    p->sqlite = b.sqlite;
    p->fingerprint = NumericsFingerprint();
    char host[256] = {};
    if (gethostname(host, sizeof host - 1) == 0) p->host = host;
    p->pid = static_cast<int64_t>(getpid());
    return p;
  }();
  return process;
}

std::string BuildText(const ProcessProvenance* b) {
  if (b == nullptr) return "a build that sends no provenance";
  std::string commit = b->git_commit.empty() ? "unknown commit" : b->git_commit.substr(0, 12);
  if (b->git_dirty) absl::StrAppend(&commit, "-dirty.", b->diff_hash);
  return absl::StrCat("mmrl-farm ", b->version, " (", commit, ")");
}

std::string FenceRefusal(const std::string& sweep, const std::string& bound_fingerprint,
                         const std::string& bound_build, const ProcessProvenance* candidate,
                         const std::string& who) {
  const std::string fingerprint = candidate != nullptr ? candidate->fingerprint : "";
  if (bound_fingerprint.empty() || fingerprint == bound_fingerprint) return "";
  return absl::StrCat(
      "sweep '", sweep, "' is bound to numerics fingerprint ", bound_fingerprint,
      " (its first run was executed by ", bound_build, "); ", who, " has ",
      fingerprint.empty() ? "no fingerprint" : absl::StrCat("fingerprint ", fingerprint), " (",
      BuildText(candidate),
      "), so its runs could differ from the sweep's: run it with a build of the sweep's "
      "numerics, or run the sweep under another name");
}

std::string VersionText(const std::string& binary) {
  const base::BuildInfo& b = base::GetBuildInfo();
  int agents = 0;
  for (const std::string& experiment : KnownExperiments()) {
    agents += static_cast<int>(KnownAgents(experiment).size());
  }
  const std::string& fingerprint = NumericsFingerprint();
  return absl::StrCat(
      binary, " ", base::CodeVersion(b), "\n",  //
      "commit       ", b.git_commit.empty() ? "unknown" : b.git_commit,
      b.git_dirty ? absl::StrCat(" with uncommitted changes (diff hash ", b.diff_hash, ")") : "",
      "\n",                               //
      "compiler     ", b.compiler, "\n",  //
      "flags        ", b.flags, "\n",     //
      "libraries    Eigen ", b.eigen, ", oneTBB ", b.tbb, ", Protobuf ", b.protobuf, ", gRPC ",
      b.grpc, ", SQLite ", b.sqlite, "\n",  //
      "numerics     ", fingerprint, " (fingerprint: ", agents,
      " canonical runs of 2-5 trials, computed in ",
      absl::StrFormat("%.1f", 1e3 * NumericsFingerprintSeconds()), " ms)\n");
}

}  // namespace mmrl::runner
