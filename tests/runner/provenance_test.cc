// Tests of runner/provenance.h and base/build_info.h: the numerics
// fingerprint is a pure function of the build's numerics, computed once; every
// executed run carries this process's provenance and its timing.
#include "runner/provenance.h"

#include <unistd.h>

#include <bit>
#include <cstdint>
#include <string>

#include "base/build_info.h"
#include "gtest/gtest.h"
#include "runner/config.h"
#include "runner/execute.h"

namespace mmrl::runner {
namespace {

TEST(ProvenanceTest, FingerprintIsSixteenHexDigitsAndComputedOnce) {
  const std::string& first = NumericsFingerprint();
  ASSERT_EQ(first.size(), 16u);
  EXPECT_EQ(first.find_first_not_of("0123456789abcdef"), std::string::npos) << first;
  EXPECT_EQ(&NumericsFingerprint(), &first);  // the same object: computed once
  EXPECT_GT(NumericsFingerprintSeconds(), 0.0);
}

// The fingerprint hashes the canonical runs' trials: computing them again
// here, a changed number would change the hash; the canonical runs must be
// deterministic for the fingerprint to mean anything.
TEST(ProvenanceTest, CanonicalRunsAreDeterministic) {
  for (const std::string& experiment : KnownExperiments()) {
    for (const std::string& agent : KnownAgents(experiment)) {
      absl::StatusOr<v1::RunSpec> spec = NewRunSpec(experiment, agent);
      ASSERT_TRUE(spec.ok()) << spec.status();
      spec->set_seed(1);
      spec->set_trials(FingerprintTrials(experiment));
      ASSERT_TRUE(Resolve(&*spec).ok()) << experiment << "/" << agent;
      absl::StatusOr<RunResult> a = ExecuteRun(*spec), b = ExecuteRun(*spec);
      ASSERT_TRUE(a.ok() && b.ok());
      ASSERT_EQ(a->trials.size(), b->trials.size());
      for (size_t t = 0; t < a->trials.size(); ++t) {
        EXPECT_EQ(a->trials[t].steps, b->trials[t].steps);
        EXPECT_EQ(std::bit_cast<uint64_t>(a->trials[t].reward),
                  std::bit_cast<uint64_t>(b->trials[t].reward));
      }
    }
  }
}

TEST(ProvenanceTest, ThisProcessHoldsTheBuildAndTheProcess) {
  const std::shared_ptr<const ProcessProvenance> p = ThisProcess();
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(ThisProcess(), p);  // one per process
  const base::BuildInfo& b = base::GetBuildInfo();
  EXPECT_EQ(p->version, b.version);
  EXPECT_EQ(p->git_commit, b.git_commit);
  EXPECT_EQ(p->git_dirty, b.git_dirty);
  EXPECT_EQ(p->diff_hash, b.diff_hash);
  EXPECT_EQ(p->git_dirty, !p->diff_hash.empty());
  EXPECT_FALSE(b.version.empty());
  EXPECT_FALSE(b.compiler.empty());
  EXPECT_NE(b.flags.find("-ffp-contract=off"), std::string::npos) << b.flags;
  for (const std::string* v : {&b.eigen, &b.tbb, &b.protobuf, &b.grpc, &b.sqlite}) {
    EXPECT_FALSE(v->empty());
  }
  EXPECT_EQ(p->fingerprint, NumericsFingerprint());
  EXPECT_EQ(p->pid, static_cast<int64_t>(getpid()));
  EXPECT_FALSE(p->host.empty());
}

TEST(ProvenanceTest, ExecuteRunStampsTheRunsProvenance) {
  absl::StatusOr<v1::RunSpec> spec = NewRunSpec("hunting", "flat-q");
  ASSERT_TRUE(spec.ok());
  spec->set_seed(3);
  spec->set_trials(20);
  ASSERT_TRUE(Resolve(&*spec).ok());
  absl::StatusOr<RunResult> r = ExecuteRun(*spec);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->provenance.process, ThisProcess());
  EXPECT_EQ(r->provenance.threads, 1);
  EXPECT_GT(r->provenance.started_unix_ms, 0);
  EXPECT_LE(r->provenance.started_unix_ms, r->provenance.finished_unix_ms);
  EXPECT_GE(r->provenance.duration_s, 0.0);
}

TEST(ProvenanceTest, VersionTextNamesEveryPart) {
  const std::string text = VersionText("mmrl");
  for (const std::string& part :
       {std::string("mmrl ") + base::CodeVersion(base::GetBuildInfo()), std::string("compiler"),
        std::string("flags"), std::string("Eigen "), std::string("oneTBB "),
        std::string("Protobuf "), std::string("gRPC "), std::string("SQLite "),
        NumericsFingerprint()}) {
    EXPECT_NE(text.find(part), std::string::npos) << part << " not in:\n" << text;
  }
}

TEST(BuildInfoTest, CodeVersionShowsTheCommitAndTheDirtyFlag) {
  base::BuildInfo b;
  b.version = "1.2.3";
  EXPECT_EQ(base::CodeVersion(b), "1.2.3 (unknown commit)");
  b.git_commit = "0123456789abcdef0123456789abcdef01234567";
  EXPECT_EQ(base::CodeVersion(b), "1.2.3 (0123456789ab)");
  b.git_dirty = true;
  b.diff_hash = "ffff0000ffff0000";
  EXPECT_EQ(base::CodeVersion(b), "1.2.3 (0123456789ab-dirty.ffff0000ffff0000)");
}

}  // namespace
}  // namespace mmrl::runner
