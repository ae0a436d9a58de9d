// Figures 5 and 6 of the report (sections/fig5_6.cc): the learned
// prediction and reward models of MLQC with 2 and 8 modules, SPEC 8's Figure
// 5 band on every seed (checks/mlqc_model.h), and their scorecard rows (also
// Fig. 5 from exact initial models plus learning).
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "dashboard/report_data.h"

namespace mmrl::dashboard {

// Figures 5 and 6: the stationary MLQC groups with 2 and 8 modules (the sweep
// "figure4-6" first, then the most snapshot trials of the first run, then
// most seeds), -1 where none has 'model' snapshots; groups from exact initial
// models are left out. exact: the stationary MLQC(2) group with exact_init
// (SPEC 8, Fig. 5: "with exact initial models plus learning"; the sweep
// "figure5-exact" first, then the same preferences).
struct Figure56Groups {
  int fig5 = -1, fig6 = -1;
  int exact = -1;
};
Figure56Groups PickFigure56Groups(const ReportData& data);

// The Figure 5 check on every seed of a group, at its latest 'model'
// snapshot: a seed holds when it has a bottom and a top module.
struct Figure56Seed {
  int run = -1;
  int64_t seed = 0;
  double L = 0;  // learning trial (inf: never)
  bool learned = false;
  int snapshot_trial = 0;
  int modules = 0, bottom = 0, top = 0;  // modules parsed, of them bottom / top
  bool ok = false;
  std::string why;  // what fails, e.g. "top: a21 +3.1 < 4"
};
struct Figure56Check {
  int group = -1;
  std::vector<Figure56Seed> seeds;  // seed order; seeds with a snapshot only
  int learned = 0, learned_ok = 0;  // learned seeds, of them holding
  int all_ok = 0;                   // holding among all seeds
  // Ranges over the bottom / top modules of the learned seeds that hold:
  // a21, max Re eig(A - BK), and the top's |wrap(peak - pi)|.
  struct Range {
    double lo = std::numeric_limits<double>::infinity();
    double hi = -std::numeric_limits<double>::infinity();
    void Add(double v) {
      lo = v < lo ? v : lo;
      hi = v > hi ? v : hi;
    }
  };
  Range bottom_a21, bottom_cl, top_a21, top_cl, top_peak_off;
};
Figure56Check CheckFigure56(const ReportData& data, int group);

}  // namespace mmrl::dashboard
