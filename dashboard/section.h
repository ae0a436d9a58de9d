// A section of the report page: one figure of the paper (2, 3, 4, 5/6, 7, 8),
// or the robustness or sensitivity tables. Each section lives in one file of
// dashboard/sections/ and owns everything of its figure: which groups of runs
// it shows (its selection), what it measures on them (its rows: each names
// the claims of the paper's sweep files it is the measured context of, with
// the fixed-seed reading of SPEC 8's band) and its charts. The sections are
// listed once, in page order, in report.cc (the registry). The scorecard's
// rows and verdicts are the claims of the paper's sweep files
// (analysis.h ComputeScorecard), not these rows.
//
// To add a claim to the scorecard, add it to its sweep file (and name it in
// the section's row that measures it); to add a chart to a figure, edit its
// section file only; to add a section, write a file and list it in the
// registry.
//
// Shared by every section: the statistics (stats.h, analysis.h), the page
// blocks and the palette (page.h), the SPEC 8 checks (checks/).
// Sections are stateless: pure functions of the data, thread-safe.
#pragma once

#include <vector>

#include "dashboard/analysis.h"
#include "dashboard/page.h"
#include "dashboard/report_data.h"

namespace mmrl::dashboard {

struct Section {
  const char* name;  // "fig2": also the id of its HTML section where it has one
  // Appends the section's measured rows, in page order; nullptr: none.
  void (*append_claims)(const ReportData& data, const std::vector<GroupStats>& stats,
                        std::vector<ClaimResult>* out);
  // Writes the section's HTML (its claim, notes and charts) to the page.
  void (*render)(const ReportData& data, const std::vector<GroupStats>& stats, Page* page);
};

// The sections (dashboard/sections/*.cc), in the registry's order.
extern const Section kFigure2Section;      // sections/fig2.cc
extern const Section kFigure3Section;      // sections/fig3.cc
extern const Section kFigure4Section;      // sections/fig4.cc
extern const Section kFigure56Section;     // sections/fig5_6.cc
extern const Section kFigure7Section;      // sections/fig7.cc
extern const Section kFigure8Section;      // sections/fig8.cc
extern const Section kRobustnessSection;   // sections/robustness.cc
extern const Section kSeedsSection;        // sections/seeds.cc
extern const Section kSensitivitySection;  // sections/sensitivity.cc
extern const Section kSearchSection;       // sections/search.cc
extern const Section kSweepClaimsSection;  // sections/sweep_claims.cc

}  // namespace mmrl::dashboard
