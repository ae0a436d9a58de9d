// "Claims of your sweeps": the claims that the sweeps of the store state in
// their files (sweep.proto `Claim`), decided by claims/evaluate.h on the done
// runs: per claim its statistic, arms, relation, the seeds used, the
// anytime-valid confidence sequence of its parameter and the verdict at the
// sweep's family-wise alpha (Holm 1979 on the anytime-valid p-values), and
// where the claim comes from. The methods, by claim: a rate by Robbins's
// beta-binomial mixture (Robbins 1970, Ann. Math. Statist. 41(5); Howard,
// Ramdas, McAuliffe & Sekhon 2021, Ann. Statist. 49(2)), a bounded mean and a
// paired mean difference by betting (Waudby-Smith & Ramdas 2024, JRSS-B
// 86(1)), "A better than B" by the sign of each seed's pair with the same
// mixture on q (stats/paired.h). Nothing for a store whose sweeps state no
// claims. No rows of the paper's scorecard.
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "claims/evaluate.h"
#include "dashboard/html.h"
#include "dashboard/section.h"

namespace mmrl::dashboard {
namespace {

const char* MethodText(stats::Method method) {
  switch (method) {
    case stats::Method::kRate:
      return "rate: Robbins's mixture";
    case stats::Method::kBettingMean:
      return "mean: betting";
    case stats::Method::kEmpiricalBernsteinMean:
      return "mean: empirical Bernstein";
    case stats::Method::kSign:
      return "q = P(A better | no tie): sign by seed";
    case stats::Method::kMeanDifference:
      return "mean of A &minus; B by seed: betting";
  }
  return "";
}

const char* VerdictClass(stats::Verdict v) {
  switch (v) {
    case stats::Verdict::kHeld:
      return "held";
    case stats::Verdict::kDidNotHold:
      return "notheld";
    default:
      return "notrun";
  }
}

// The interval cell: the CS and its method.
std::string IntervalCell(const claims::ClaimResult& c) {
  if (!c.status.ok()) return std::string("&ndash;");
  if (c.evaluation.seeds == 0) return std::string("none yet");
  return absl::StrCat(IntervalText(c.evaluation.interval.lo, c.evaluation.interval.hi, 3),
                      "<br><span class=\"note\">", MethodText(c.stats_claim.method), ", ",
                      Num(100 * (1 - c.stats_claim.alpha), 3), "%</span>");
}

std::string SeedsCell(const claims::ClaimResult& c) {
  const int64_t ties = c.evaluation.seeds - c.evaluation.used;
  return absl::StrCat(c.seeds.size(), ties > 0 ? absl::StrCat(" (", ties, " ties)") : "");
}

std::string VerdictCell(const claims::ClaimResult& c) {
  if (!c.status.ok()) return absl::StrCat("undecided: ", H(std::string(c.status.message())));
  return H(claims::VerdictText(c.family_verdict, c.evaluation.seeds));
}

std::string Row(const claims::SweepClaims& s, const claims::ClaimResult& c) {
  return absl::StrCat("<tr><td>", H(s.sweep), "</td><td>", H(c.claim.name()), "</td><td>",
                      H(c.statistic_text), "</td><td>", H(c.arms_text), "</td><td>",
                      H(c.relation_text), "</td><td>", SeedsCell(c), "</td><td>", IntervalCell(c),
                      "</td><td class=\"", VerdictClass(c.family_verdict), "\">", VerdictCell(c),
                      "</td><td>", H(c.claim.source()), "</td></tr>\n");
}

void Render(const ReportData& data, const std::vector<GroupStats>&, Page* page) {
  if (data.sweep_claims.empty()) return;
  page->Add(
      "<section id=\"sweep-claims\"><h2>Claims of your sweeps</h2>\n<p>The claims your sweep "
      "files state, each decided by an anytime-valid confidence sequence of its parameter, "
      "valid however often it is looked at and whenever seeds stop: <i>held</i> when the "
      "sequence lies inside the claim, <i>did not hold</i> when it lies outside, otherwise "
      "<i>undecided</i> at the seeds used. Rates by Robbins's beta-binomial mixture (Robbins "
      "1970, Ann. Math. Statist. 41(5)); bounded means and seed-paired mean differences by "
      "betting (Waudby-Smith &amp; Ramdas 2024, JRSS-B 86(1)); &ldquo;A better than B&rdquo; by "
      "the sign of each seed's pair (ties dropped). The verdict holds for the sweep's claims "
      "together at its family-wise alpha: Holm's step-down (Holm 1979, Scand. J. Statist. "
      "6(2)) on the anytime-valid p-values. Runs pair by seed: agents with the same seed face "
      "the same prey kinds and starts.</p>\n<div class=\"scroll\"><table><tr><th>sweep</th>"
      "<th>claim</th><th>statistic</th><th>arms</th><th>relation</th><th>seeds used</th>"
      "<th>interval</th><th>verdict</th><th>source</th></tr>\n");
  for (const claims::SweepClaims& s : data.sweep_claims) {
    for (const claims::ClaimResult& c : s.claims) page->Add(Row(s, c));
  }
  page->Add("</table></div>\n");
  for (const claims::SweepClaims& s : data.sweep_claims) {
    page->Add(absl::StrFormat(
        "<p class=\"note\">%s: family-wise alpha %s across its %d claims%s.</p>\n", H(s.sweep),
        Num(s.family_alpha, 3), static_cast<int>(s.claims.size()),
        s.runs_not_done > 0 ? absl::StrCat("; ", s.runs_not_done, " runs not done yet") : ""));
  }
  page->Add("</section>\n");
}

}  // namespace

const Section kSweepClaimsSection = {"sweep-claims", nullptr, Render};

}  // namespace mmrl::dashboard
