#include "claims/adaptive.h"

#include <algorithm>
#include <map>
#include <set>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "runner/claim_spec.h"
#include "runner/sweep.h"

namespace mmrl::claims {

bool HasAdaptiveSeeds(const v1::Sweep& sweep) {
  if (sweep.claims().empty()) return false;
  return std::any_of(sweep.studies().begin(), sweep.studies().end(), [](const v1::Study& s) {
    const absl::StatusOr<runner::StudySeeds> seeds = runner::ReadStudySeeds(s, "");
    return seeds.ok() && seeds->adaptive;
  });
}

absl::StatusOr<std::optional<SeedBatch>> NextSeedBatch(
    const v1::Sweep& stored, const SweepClaims& decided,
    const std::vector<runner::ExpandedRun>* expanded) {
  // The undecided claims, by name (the claims of `stored`, as evaluated).
  std::set<std::string> undecided;
  for (const ClaimResult& c : decided.claims) {
    if (c.status.ok() && c.family_verdict == stats::Verdict::kUndecided) {
      undecided.insert(c.claim.name());
    }
  }
  if (undecided.empty()) return std::optional<SeedBatch>();
  std::vector<runner::ExpandedRun> expanded_here;
  if (expanded == nullptr) {
    absl::StatusOr<std::vector<runner::ExpandedRun>> runs =
        runner::ExpandSweep(stored, runner::kMaxRunsPerSweep);
    if (!runs.ok()) return runs.status();
    expanded_here = *std::move(runs);
    expanded = &expanded_here;
  }
  // Which studies each undecided claim selects runs of.
  std::map<int, std::vector<std::string>> why;  // study -> claims
  for (const v1::Claim& claim : stored.claims()) {
    if (undecided.count(claim.name()) == 0) continue;
    std::set<int> studies;
    for (const runner::ExpandedRun& run : *expanded) {
      if (studies.count(run.study) != 0) continue;
      for (const v1::ArmSelector* arm : {&claim.arm_a(), &claim.arm_b()}) {
        if (arm == &claim.arm_b() && !runner::IsTwoArm(claim.relation())) continue;
        const absl::StatusOr<bool> selects = runner::Selects(*arm, run.spec, "arm");
        if (selects.ok() && *selects) studies.insert(run.study);
      }
    }
    for (int s : studies) why[s].push_back(claim.name());
  }
  SeedBatch batch;
  batch.grown = stored;
  for (const auto& [si, names] : why) {
    v1::Study& study = *batch.grown.mutable_studies(si);
    const absl::StatusOr<runner::StudySeeds> seeds =
        runner::ReadStudySeeds(study, absl::StrCat("studies[", si, "]"));
    if (!seeds.ok()) return seeds.status();
    if (!seeds->adaptive || seeds->planned >= seeds->max) continue;
    const int next = std::min(seeds->planned + seeds->batch, seeds->max);
    study.set_planned_seeds(next);
    const uint64_t first = study.has_first_seed() ? study.first_seed() : 1;
    batch.lines.push_back(absl::StrCat("studies[", si, "]: seeds ", first + seeds->planned, "-",
                                       first + next - 1, " (undecided at ", seeds->planned,
                                       " seeds: ", absl::StrJoin(names, ", "), ")"));
  }
  if (batch.lines.empty()) return std::optional<SeedBatch>();
  return std::optional<SeedBatch>(std::move(batch));
}

std::vector<v1::ClaimState> ClaimStates(const SweepClaims& decided) {
  std::vector<v1::ClaimState> out;
  for (const ClaimResult& c : decided.claims) {
    v1::ClaimState& s = out.emplace_back();
    s.set_name(c.claim.name());
    s.set_verdict(VerdictText(c.family_verdict, c.evaluation.seeds));
    s.set_seeds(static_cast<int64_t>(c.seeds.size()));
    if (c.status.ok()) {
      s.set_lo(c.evaluation.interval.lo);
      s.set_hi(c.evaluation.interval.hi);
      for (const SeedStep& step : c.history) {
        if (step.verdict != stats::Verdict::kUndecided) {
          s.set_decided_at(step.seeds);
          break;
        }
      }
    } else {
      s.set_note(std::string(c.status.message()));
    }
  }
  return out;
}

std::string ClaimLines(const std::vector<v1::ClaimState>& claims) {
  std::string out;
  for (const v1::ClaimState& c : claims) {
    absl::StrAppend(&out, "  claim ", c.name(), ": ", c.verdict());
    if (c.note().empty()) {
      // "undecided at N seeds" says its seeds already.
      if (!absl::StartsWith(c.verdict(), "undecided")) {
        absl::StrAppend(&out, " at ", c.seeds(), " seeds");
        if (c.decided_at() > 0) absl::StrAppend(&out, " (decided after ", c.decided_at(), ")");
      }
      absl::StrAppend(&out, absl::StrFormat(", interval [%.4g, %.4g]\n", c.lo(), c.hi()));
    } else {
      absl::StrAppend(&out, " (", c.note(), ")\n");
    }
  }
  return out;
}

}  // namespace mmrl::claims
