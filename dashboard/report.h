// The report page: one self-contained HTML file (no server, no network) that
// shows, section by section, the paper's claims beside the reproduced charts.
//
//   scorecard         every claim of SPEC 8 with its measured value and verdict
//   Figure 2          steps per trial in 200-trial epochs, mean over seeds with a
//                     95% Student-t band, and the computed optimum
//   Figure 3          per-module value and prediction maps (7x7) of one MMRL run
//   Figures 4-8       pendulum results, from whatever pendulum data the store holds
//   robustness        per group: final performance (t and bootstrap intervals),
//                     trials to criterion, success and specialisation rates, and
//                     Mann-Whitney U of MMRL against each baseline
//   sensitivity       final performance against each swept parameter
//
// Charts are Vega-Lite specs rendered by the inlined vega-embed (SVG). Text
// from the database is escaped (dashboard/html.h). The output depends only on
// the database's contents (no timestamp), so it can be compared byte for byte.
#pragma once

#include <string>

#include "dashboard/report_data.h"

namespace mmrl::dashboard {

struct ReportSummary {
  int charts = 0;  // chart containers on the page
  // The scorecard's rows by verdict (undecided: at the seeds used).
  int claims = 0, held = 0, not_held = 0, undecided = 0, not_run = 0, not_measurable = 0;
};

std::string RenderReport(const ReportData& data, ReportSummary* summary = nullptr);

// Starts solving the pendulum optima Figures 7 and 8 will ask for
// (dashboard/pendulum_optimum.h); reads only data's runs and groups, so that
// LoadReportData can call it as soon as they are read and the solves run
// while the rest of the store is read.
void PrefetchOptima(const ReportData& data);

}  // namespace mmrl::dashboard
