// "Claims of your sweeps": the claims that the sweeps of the store state in
// their files (sweep.proto `Claim`), decided by claims/evaluate.h on the done
// runs. First a summary in plain words, figure by figure (a claim's figure is
// its sweep's, dashboard/claims_view.h FigureOfSweep): how many held, which
// did not, and for each undecided claim its interval, the value it still
// straddles and the smallest effect its seeds can detect. Then a row per
// claim: its name and source, statistic and relation, arms, the seeds used,
// the anytime-valid confidence sequence of its parameter, a chart of that
// sequence after every seed (ClaimResult::history), the verdict at the
// sweep's family-wise alpha (Holm 1979 on the anytime-valid p-values) and
// its tier (floor / goal / the paper's words / user). The methods, by claim:
// a rate by Robbins's beta-binomial mixture (Robbins 1970, Ann. Math.
// Statist. 41(5); Howard, Ramdas, McAuliffe & Sekhon 2021, Ann. Statist.
// 49(2)), a bounded mean and a paired mean difference by betting
// (Waudby-Smith & Ramdas 2024, JRSS-B 86(1)), "A better than B" by the sign
// of each seed's pair with the same mixture on q (stats/paired.h). Nothing
// for a store whose sweeps state no claims. No rows of the paper's
// scorecard.
#include <cmath>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "claims/evaluate.h"
#include "dashboard/claims_view.h"
#include "dashboard/html.h"
#include "dashboard/section.h"
#include "runner/claim_spec.h"

namespace mmrl::dashboard {
namespace {

std::string MethodText(const stats::Claim& claim) {
  switch (claim.method) {
    case stats::Method::kRate:
      return "rate: Robbins's mixture";
    case stats::Method::kBettingMean:
      return "mean: betting";
    case stats::Method::kEmpiricalBernsteinMean:
      return "mean: empirical Bernstein";
    case stats::Method::kSign:
      return "q = P(A better | no tie): sign by seed";
    case stats::Method::kMeanDifference:  // better-oriented: > 0 when A is better
      return absl::StrCat(H(claims::ParameterText(claim)), " by seed: betting");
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

// A number of the claim's parameter in running text.
std::string Value(double v) { return Num(v, std::fabs(v) >= 100 ? 1 : 3); }

// The interval cell: the CS and its method.
std::string IntervalCell(const claims::ClaimResult& c) {
  if (!c.status.ok()) return std::string("&ndash;");
  if (c.evaluation.seeds == 0) return std::string("none yet");
  return absl::StrCat(IntervalText(c.evaluation.interval.lo, c.evaluation.interval.hi, 3),
                      "<br><span class=\"note\">", MethodText(c.stats_claim), ", ",
                      absl::StrFormat("%g", 100 * (1 - c.stats_claim.alpha)), "%</span>");
}

std::string SeedsCell(const claims::ClaimResult& c) {
  const int64_t ties = c.evaluation.seeds - c.evaluation.used;
  return absl::StrCat(c.seeds.size(), ties > 0 ? absl::StrCat(" (", ties, " ties)") : "");
}

std::string VerdictCell(const claims::ClaimResult& c) {
  if (!c.status.ok()) return absl::StrCat("undecided: ", H(std::string(c.status.message())));
  std::string text = H(claims::VerdictText(c.family_verdict, c.evaluation.seeds));
  // Holm across the sweep's claims is stricter than the claim alone.
  if (c.own_verdict != c.family_verdict) {
    absl::StrAppend(&text, "<br><span class=\"note\">alone, at its alpha ",
                    Num(c.stats_claim.alpha, 3), ": ", stats::VerdictName(c.own_verdict),
                    "</span>");
  }
  return text;
}

// Where the interval lies against the values the claim is decided against:
// "still contains 0.9", "lies below 0.9", "lies outside [-0.1, 0.1]".
std::string Position(const stats::Interval& in, const std::vector<double>& bounds) {
  std::vector<std::string> inside;
  for (double b : bounds) {
    if (in.Contains(b)) inside.push_back(Value(b));
  }
  if (!inside.empty()) return absl::StrCat("still contains ", absl::StrJoin(inside, " and "));
  if (bounds.empty()) return "";
  if (in.hi < bounds.front()) return absl::StrCat("lies below ", Value(bounds.front()));
  if (in.lo > bounds.back()) return absl::StrCat("lies above ", Value(bounds.back()));
  return absl::StrCat("lies between ", Value(bounds.front()), " and ", Value(bounds.back()));
}

// " (statistic, arms: relation)", of the parts known ("" if none: a claim
// whose arm selected no run yet).
std::string Describe(const claims::ClaimResult& c) {
  std::vector<std::string> parts;
  for (const std::string* part : {&c.statistic_text, &c.arms_text}) {
    if (!part->empty()) parts.push_back(H(*part));
  }
  std::string text = absl::StrJoin(parts, ", ");
  if (!c.relation_text.empty()) {
    absl::StrAppend(&text, text.empty() ? "" : ": ", H(c.relation_text));
  }
  return text.empty() ? "" : absl::StrCat(" (", text, ")");
}

// One claim that did not hold or is undecided, in plain words.
std::string SummaryItem(const claims::ClaimResult& c) {
  const std::string what = absl::StrCat("<i>", H(c.claim.name()), "</i>", Describe(c));
  if (!c.status.ok()) {
    return absl::StrCat(what, " could not be decided: ", H(std::string(c.status.message())));
  }
  if (c.history.empty()) return absl::StrCat(what, " has no done seed yet");
  const std::string param = claims::ParameterText(c.stats_claim);
  const std::string where =
      Position(c.evaluation.interval, claims::DecisionBoundaries(c.stats_claim));
  const std::string interval =
      absl::StrCat("its ", H(param), " is in ",
                   IntervalText(c.evaluation.interval.lo, c.evaluation.interval.hi, 3), " at ",
                   c.history.back().seeds, " seeds, which ", where);
  if (ShownVerdict(c) == stats::Verdict::kDidNotHold) {
    return absl::StrCat(what, " did not hold: ", interval);
  }
  if (c.evaluation.contradictory) {
    // stats/decisions.h: both p-values small, or the sequence emptied.
    return absl::StrCat(what, " is undecided at ", c.history.back().seeds,
                        " seeds: its seeds contradict a constant ", H(param),
                        " (the sequence emptied; probability at most alpha if it is constant), "
                        "last ",
                        IntervalText(c.evaluation.interval.lo, c.evaluation.interval.hi, 3));
  }
  std::string item = absl::StrCat(what, " is undecided at ", c.history.back().seeds,
                                  " seeds: ", interval, "; it is decided once the interval (now ",
                                  Value(c.evaluation.interval.Width()), " wide) clears that");
  const double d = SmallestDetectableEffectOf(c);
  if (!std::isnan(d)) {
    absl::StrAppend(&item, ". With these seeds a fixed-n ",
                    runner::IsTwoArm(c.claim.relation()) ? "two-sample" : "one-sample",
                    " t test (5%, 80% power) detects only effects of d &ge; ", Num(d, 2));
  }
  return item;
}

// The summary: one paragraph per figure.
std::string Summary(const std::vector<FigureTally>& figures) {
  std::string out = "<div class=\"claims-summary\">\n";
  for (const FigureTally& f : figures) {
    const int n = static_cast<int>(f.claims.size());
    std::string counts = absl::StrCat(f.held, " of ", n, n == 1 ? " claim" : " claims", " held");
    if (f.not_held > 0) absl::StrAppend(&counts, ", ", f.not_held, " did not hold");
    if (f.undecided > 0) absl::StrAppend(&counts, ", ", f.undecided, " undecided");
    absl::StrAppend(&out, "<p><b>", H(f.figure), "</b>: ", counts, ".");
    std::vector<std::string> items;
    for (const claims::ClaimResult* c : f.claims) {
      if (ShownVerdict(*c) != stats::Verdict::kHeld) items.push_back(SummaryItem(*c));
    }
    if (!items.empty()) {
      absl::StrAppend(&out, "</p>\n<ul><li>", absl::StrJoin(items, ".</li>\n<li>"),
                      ".</li></ul>\n");
    } else {
      out += "</p>\n";
    }
  }
  out += "</div>\n";
  return out;
}

void Row(const claims::SweepClaims& s, const claims::ClaimResult& c, Page* page) {
  page->Add(absl::StrCat(
      "<tr><td>", H(s.sweep), "</td><td class=\"claim-name\"><b>", H(c.claim.name()),
      "</b><br><span class=\"note\">", H(c.claim.source()), "</span></td><td>", H(c.statistic_text),
      c.relation_text.empty() ? "" : "<br>", H(c.relation_text), "</td><td>", H(c.arms_text),
      "</td><td>", SeedsCell(c), "</td><td>", IntervalCell(c), "</td><td>"));
  const std::string spec = HistoryChartSpec(c);
  if (!spec.empty()) {
    page->Chart(spec);
  } else {
    page->Add("&ndash;");
  }
  page->Add(absl::StrCat("</td><td class=\"", VerdictClass(ShownVerdict(c)), "\">", VerdictCell(c),
                         "</td><td>", H(TierText(c.claim.tier())), "</td></tr>\n"));
}

void Render(const ReportData& data, const std::vector<GroupStats>&, Page* page) {
  const std::vector<FigureTally> figures = TallyByFigure(data.sweep_claims);
  if (figures.empty()) return;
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
      "the same prey kinds and starts.</p>\n");
  page->Add(Summary(figures));
  page->Add(
      "<p class=\"note\">Chart: the interval after each seed, in seed order (one step per seed; "
      "green where the claim alone, at its own alpha, held after that seed, red where it did not "
      "hold, lilac undecided); the dashed line is the value the claim is decided against (its "
      "threshold, 1/2 for q, 0 or the margin for a mean difference). The interval never widens: "
      "each sequence reports its running intersection. The smallest effect d is a yardstick of "
      "what the seeds can tell apart (Cohen's d at a fixed number of seeds, as in &ldquo;Across "
      "seeds&rdquo;), not how the claims are decided.</p>\n"
      "<div class=\"scroll\"><table><tr><th>sweep</th><th>claim</th><th>statistic</th>"
      "<th>arms</th><th>seeds used</th><th>interval</th><th>over seeds</th><th>verdict</th>"
      "<th>tier</th></tr>\n");
  for (const claims::SweepClaims& s : data.sweep_claims) {
    for (const claims::ClaimResult& c : s.claims) Row(s, c, page);
  }
  page->Add("</table></div>\n");
  for (const claims::SweepClaims& s : data.sweep_claims) {
    if (s.claims.empty()) continue;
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
