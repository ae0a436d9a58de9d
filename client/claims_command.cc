#include "client/claims_command.h"

#include <filesystem>
#include <ostream>

#include "absl/strings/str_format.h"
#include "base/exit_codes.h"
#include "base/flags.h"
#include "claims/evaluate.h"
#include "server/store/results_reader.h"

namespace mmrl::cli {
namespace {

const std::vector<FlagSpec> kFlags = {
    {"db", "FILE", "results database to read (opened read-only)"},
    {"sweep", "NAME", "only this sweep's claims (default: every sweep that states claims)"},
};

constexpr const char* kHelp =
    R"(usage: mmrl claims --db FILE [--sweep NAME]

Decides the claims that sweep files state (their "claims" list) on the finished
runs of the database and prints, per claim: its source, statistic, arms, the
seeds used, the anytime-valid confidence sequence of its parameter and the
verdict: held, did not hold, or undecided at N seeds. The verdict holds at the
sweep's family-wise claims_alpha (Holm across its claims); a claim's own
verdict at its alpha is shown beside it. Valid however often it is looked at.

options:
)";

int Usage(std::ostream& err, const std::string& message) {
  err << "mmrl claims: " << message << "\ntry 'mmrl claims --help'\n";
  return kExitUsage;
}

int Failure(std::ostream& err, const std::string& message) {
  err << "mmrl claims: " << message << "\n";
  return kExitFailure;
}

std::string Interval(const claims::ClaimResult& c) {
  if (c.evaluation.seeds == 0) return "none yet";
  const char* what = "";
  switch (c.stats_claim.method) {
    case stats::Method::kRate:
      what = "rate";
      break;
    case stats::Method::kBettingMean:
    case stats::Method::kEmpiricalBernsteinMean:
      what = "mean";
      break;
    case stats::Method::kSign:
      what = "q = P(A better | no tie)";
      break;
    case stats::Method::kMeanDifference:
      what = "mean of A - B, better > 0";
      break;
  }
  return absl::StrFormat("[%.4g, %.4g] (%s, %g%% confidence sequence)", c.evaluation.interval.lo,
                         c.evaluation.interval.hi, what, 100 * (1 - c.stats_claim.alpha));
}

void Print(const claims::SweepClaims& s, std::ostream& out) {
  out << "sweep " << s.sweep << ": " << s.claims.size() << " claim"
      << (s.claims.size() == 1 ? "" : "s") << ", family-wise alpha " << s.family_alpha << " (Holm)";
  if (s.runs_not_done > 0) out << "; " << s.runs_not_done << " runs not done yet";
  out << "\n";
  for (const claims::ClaimResult& c : s.claims) {
    out << "\n  claim " << c.claim.name() << ": "
        << claims::VerdictText(c.family_verdict, c.evaluation.seeds) << "\n";
    if (!c.claim.source().empty()) out << "    source:    " << c.claim.source() << "\n";
    out << "    statistic: " << c.statistic_text << "\n";
    out << "    arms:      " << c.arms_text << "\n";
    if (!c.status.ok()) {
      out << "    not decided: " << c.status.message() << "\n";
      continue;
    }
    out << "    relation:  " << c.relation_text << ", alpha " << c.stats_claim.alpha << "\n";
    out << "    seeds:     " << c.seeds.size() << " used";
    if (!c.seeds.empty()) out << " (" << c.seeds.front() << ".." << c.seeds.back() << ")";
    if (c.evaluation.used != c.evaluation.seeds) {
      out << ", " << c.evaluation.seeds - c.evaluation.used << " ties dropped";
    }
    if (c.missing > 0) out << ", " << c.missing << " runs left out (no pair or not measurable)";
    out << "\n";
    out << "    interval:  " << Interval(c) << "\n";
    out << absl::StrFormat("    p-values:  held %.3g, did not hold %.3g (anytime-valid)\n",
                           c.evaluation.p_held, c.evaluation.p_not_held);
    out << "    verdict:   " << claims::VerdictText(c.family_verdict, c.evaluation.seeds)
        << " (family-wise); on its own at alpha " << c.stats_claim.alpha << ": "
        << claims::VerdictText(c.own_verdict, c.evaluation.seeds) << "\n";
  }
}

}  // namespace

int CmdClaims(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err) {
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
  std::optional<std::string> sweep;
  if (args->Get("sweep")) sweep = *args->Get("sweep");
  if (!std::filesystem::exists(db)) return Failure(err, "no database at '" + db + "'");
  absl::StatusOr<std::unique_ptr<store::ResultsReader>> reader = store::ResultsReader::Open(db);
  if (!reader.ok()) return Failure(err, std::string(reader.status().message()));
  if (absl::Status s = (*reader)->BeginRead(); !s.ok())
    return Failure(err, std::string(s.message()));
  absl::StatusOr<std::vector<claims::SweepClaims>> all =
      claims::EvaluateStoreClaims(**reader, sweep);
  (void)(*reader)->EndRead();
  if (!all.ok()) return Failure(err, std::string(all.status().message()));
  if (all->empty()) {
    out << (sweep ? "sweep " + *sweep + " states no claims"
                  : "no sweep in " + db + " states claims")
        << "\n";
    return kExitOk;
  }
  for (size_t i = 0; i < all->size(); ++i) {
    if (i > 0) out << "\n";
    Print((*all)[i], out);
  }
  return kExitOk;
}

}  // namespace mmrl::cli
