#include "dashboard/report.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <set>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "dashboard/analysis.h"
#include "dashboard/chart_assets.h"
#include "dashboard/html.h"
#include "dashboard/page.h"
#include "dashboard/pendulum_optimum.h"
#include "dashboard/section.h"
#include "dashboard/sections/fig7.h"
#include "dashboard/sections/fig8.h"

namespace mmrl::dashboard {
namespace {

constexpr char kStyle[] = R"vl(
body{font-family:system-ui,-apple-system,"Segoe UI",Helvetica,Arial,sans-serif;margin:24px auto;max-width:1200px;color:#222;padding:0 16px}
h1{font-size:1.6em;margin-bottom:4px}h2{border-bottom:1px solid #ccc;padding-bottom:4px;margin-top:36px}
table{border-collapse:collapse;font-size:13px;margin:8px 0}th,td{border:1px solid #ddd;padding:4px 6px;text-align:left;vertical-align:top}
th{background:#f3f3f3}.held{background:#d9f2d9;font-weight:bold}.notheld{background:#f8d3d0;font-weight:bold}.notrun{background:#eee;color:#555}
.fig{display:flex;gap:20px;align-items:flex-start;flex-wrap:wrap}.claim{flex:0 0 260px;background:#f7f7fb;border-left:4px solid #6a6fb5;padding:8px 12px;font-size:14px}
.note{font-size:12px;color:#444}.charts{flex:1 1 640px}.chart{margin:6px 0 18px 0}.scroll{overflow-x:auto}.meta{color:#555;font-size:13px}
small{color:#666}.tally{font-weight:bold}.builds td{font-size:12px}.flag{color:#a4261b;font-weight:bold}
)vl";

constexpr char kPageScript[] = R"vl(
(function () {
  var divs = document.querySelectorAll('div.chart');
  var jobs = [];
  for (var i = 0; i < divs.length; ++i) {
    (function (div) {
      var spec = JSON.parse(document.getElementById(div.getAttribute('data-spec')).textContent);
      jobs.push(vegaEmbed(div, spec, {renderer: 'svg', actions: false}).catch(function (e) {
        console.error('chart ' + div.id + ' failed: ' + e);
        div.textContent = 'chart failed: ' + e;
      }));
    })(divs[i]);
  }
  Promise.all(jobs).then(function () { document.body.setAttribute('data-charts', 'done'); });
})();
)vl";

// The registry: every section of the page, in page order. Their rows, in
// this order, are the measured context of the scorecard's claims.
constexpr const Section* kSections[] = {
    &kFigure2Section,     &kFigure3Section, &kFigure4Section,     &kFigure56Section,
    &kFigure7Section,     &kFigure8Section, &kRobustnessSection,  &kSeedsSection,
    &kSensitivitySection, &kSearchSection,  &kSweepClaimsSection,
};

void RenderScorecard(const std::vector<ClaimResult>& claims, Page* page, ReportSummary* sum) {
  page->Add(
      "<section id=\"scorecard\"><h2>Scorecard</h2><p>Each claim of the paper as the paper's "
      "sweep files state it (sweeps/*.json: its source, the per-run statistic, the arms and the "
      "relation), decided on the seeds in this database by an anytime-valid confidence sequence "
      "(valid however often it is looked at and whenever seeds stop), Holm across each sweep's "
      "claims: <i>held</i>, <i>did not hold</i>, or <i>undecided</i> at the seeds used. Beside "
      "it, what the figure's section measures. Computed when this file was generated.</p>"
      "<div class=\"scroll\"><table class=\"score\"><tr><th>figure</th><th>claim (source)</th>"
      "<th>tier</th><th>statistic and relation</th><th>seeds</th><th>interval</th>"
      "<th>measured</th><th>verdict</th></tr>\n");
  if (claims.empty()) {
    page->Add(
        "<tr><td colspan=\"8\">No claims of the paper's sweeps in this database (run "
        "scripts/reproduce.sh; a sweep's own claims are under &ldquo;Claims of your "
        "sweeps&rdquo;).</td></tr>\n");
  }
  for (const ClaimResult& c : claims) {
    const char* cls = c.verdict == Verdict::kHeld      ? "held"
                      : c.verdict == Verdict::kNotHeld ? "notheld"
                                                       : "notrun";
    const std::string verdict = c.verdict == Verdict::kUndecided
                                    ? absl::StrCat("undecided at ", c.seeds, " seeds")
                                    : std::string(VerdictText(c.verdict));
    page->Add(absl::StrCat(
        "<tr><td>", H(c.figure), "</td><td>", H(c.claim), "</td><td>", H(c.tier), "</td><td>",
        H(c.band), "</td><td>", c.seeds >= 0 ? absl::StrCat(c.seeds) : std::string("&ndash;"),
        "</td><td>", H(c.interval), "</td><td>", H(c.measured.empty() ? "no data" : c.measured),
        "</td><td class=\"", cls, "\">", H(verdict), "</td></tr>\n"));
    ++sum->claims;
    switch (c.verdict) {
      case Verdict::kHeld:
        ++sum->held;
        break;
      case Verdict::kNotHeld:
        ++sum->not_held;
        break;
      case Verdict::kNotRun:
        ++sum->not_run;
        break;
      case Verdict::kNotMeasurable:
        ++sum->not_measurable;
        break;
      case Verdict::kUndecided:
        ++sum->undecided;
        break;
    }
  }
  page->Add(absl::StrFormat(
      "</table></div><p class=\"tally\">%d held, %d did not hold, %d undecided, %d not run, %d "
      "not measurable.</p></section>\n",
      sum->held, sum->not_held, sum->undecided, sum->not_run, sum->not_measurable));
}

// The versions that computed the runs (the provenance table): one row per
// build, dirty builds and a mix of numerics fingerprints flagged.
std::string Provenance(const ReportData& data) {
  if (data.builds.empty()) return "";
  std::set<std::string> fingerprints;
  int64_t dirty_runs = 0, unknown_runs = 0;
  std::string rows;
  for (const store::BuildGroup& b : data.builds) {
    if (!b.known) {
      unknown_runs += b.runs;
      absl::StrAppend(&rows,
                      "<tr><td colspan=\"5\">unknown (no provenance: an older store or "
                      "build)</td><td>",
                      b.runs, "</td></tr>\n");
      continue;
    }
    fingerprints.insert(b.fingerprint);
    if (b.git_dirty) dirty_runs += b.runs;
    const std::string commit = b.git_commit.empty() ? "unknown commit" : b.git_commit.substr(0, 12);
    absl::StrAppend(&rows, "<tr><td><code>", H(b.version), " ", H(commit), "</code>",
                    b.git_dirty ? absl::StrCat(" <span class=\"flag\">dirty</span> (diff <code>",
                                               H(b.diff_hash), "</code>)")
                                : "",
                    "</td><td><code>", H(b.fingerprint), "</code></td><td>", H(b.compiler),
                    "<br><small>", H(b.flags), "</small></td><td>Eigen ", H(b.eigen), ", oneTBB ",
                    H(b.tbb), ", Protobuf ", H(b.protobuf), ", gRPC ", H(b.grpc), ", SQLite ",
                    H(b.sqlite), "</td><td>", b.hosts, "</td><td>", b.runs, "</td></tr>\n");
  }
  std::string flags;
  if (fingerprints.size() > 1) {
    std::string list;
    for (const std::string& f : fingerprints)
      absl::StrAppend(&list, list.empty() ? "" : ", ", H(f));
    absl::StrAppend(&flags, " <span class=\"flag\">Mixed numerics: ", fingerprints.size(),
                    " fingerprints (", list,
                    "); runs of one configuration and seed may differ between them.</span>");
  }
  if (dirty_runs > 0) {
    absl::StrAppend(&flags, " <span class=\"flag\">", dirty_runs,
                    " runs from dirty builds (uncommitted changes: the commit alone does not "
                    "say what ran).</span>");
  }
  if (unknown_runs > 0) absl::StrAppend(&flags, " ", unknown_runs, " runs of unknown provenance.");
  const size_t known = data.builds.size() - (unknown_runs > 0 ? 1 : 0);
  return absl::StrCat(
      "<p class=\"meta\" id=\"provenance\">Code versions of the finished runs (", known,
      known == 1 ? " build" : " builds", " recorded).", flags,
      "</p>\n<table class=\"builds\"><tr><th>version</th><th>numerics fingerprint</th>"
      "<th>compiler and flags</th><th>libraries</th><th>hosts</th><th>runs</th></tr>\n",
      rows, "</table>\n");
}

// The page's title and what the database holds.
std::string Header(const ReportData& data) {
  std::string sweeps;
  for (const std::string& s : data.sweeps)
    absl::StrAppend(&sweeps, sweeps.empty() ? "" : ", ", H(s));
  return absl::StrCat(
      "<h1>mmrl-farm report: Doya et al. 2002, multiple model-based RL</h1>\n<p class=\"meta\">"
      "Database <code>",
      H(data.db_path), "</code> (schema version ", data.schema_version, ")",
      data.sweep_filter ? absl::StrCat(", sweep <code>", H(*data.sweep_filter), "</code>") : "",
      ". Sweeps: ", sweeps.empty() ? "none" : sweeps, ". ", data.runs.size(), " finished runs in ",
      data.groups.size(), " configurations",
      data.runs_not_done > 0 ? absl::StrCat("; ", data.runs_not_done,
                                            " runs not finished (pending, running, failed or "
                                            "cancelled) are left out")
                             : "",
      data.duplicate_runs > 0
          ? absl::StrCat("; ", data.duplicate_runs,
                         " runs left out as exact repeats (same configuration and seed as a run "
                         "already counted, keyed under another parameter name)")
          : "",
      ".</p>\n", Provenance(data));
}

}  // namespace

std::vector<ClaimResult> ComputeSectionRows(const ReportData& data,
                                            const std::vector<GroupStats>& stats) {
  std::vector<ClaimResult> out;
  for (const Section* s : kSections) {
    if (s->append_claims != nullptr) s->append_claims(data, stats, &out);
  }
  return out;
}

void PrefetchOptima(const ReportData& data) {
  // In one call: tasks that differ only in the trial's length (Figure 7's
  // 20-s trials, Figure 8's 40-s ones of the same pendulum) share a solve.
  std::vector<std::pair<int, int>> runs = Figure8OptimumRuns(data);
  for (const std::pair<int, int>& r : Figure7OptimumRuns(data)) runs.push_back(r);
  PrefetchPendulumOptima(data, runs);
}

std::string RenderReport(const ReportData& data, ReportSummary* summary) {
  ReportSummary local;
  ReportSummary* sum = summary != nullptr ? summary : &local;
  *sum = ReportSummary();
  const std::vector<GroupStats> stats = ComputeGroupStats(data);
  const std::vector<ClaimResult> claims = ComputeScorecard(data, stats);

  Page page;
  page.Add(Header(data));
  RenderScorecard(claims, &page, sum);
  for (const Section* s : kSections) s->render(data, stats, &page);
  sum->charts = page.charts();

  int count = 0;
  const ChartAsset* assets = ChartAssets(&count);
  std::string libs_text;
  for (int i = 0; i < count; ++i) {
    absl::StrAppend(&libs_text, i ? ", " : "", std::string(assets[i].name), " ",
                    std::string(assets[i].version));
  }
  std::string out;
  out.reserve(page.body().size() + 900000);
  absl::StrAppend(
      &out,
      "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n"
      "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
      "<title>mmrl-farm report</title>\n<style>",
      kStyle, "</style></head>\n<body>\n", page.body(),
      "<p class=\"meta\">Generated by <code>mmrl report</code>; charts drawn offline by ",
      libs_text, " (inlined).</p>\n");
  for (int i = 0; i < count; ++i) {
    out += "<script>";
    out.append(assets[i].script);
    out += "</script>\n";
  }
  absl::StrAppend(&out, "<script>", kPageScript, "</script>\n</body></html>\n");
  return out;
}

}  // namespace mmrl::dashboard
