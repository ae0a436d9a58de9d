// Figure 3 of the report (sections/fig3.cc): the value and prediction maps
// of one MMRL run's modules, and their scorecard rows (SPEC 8, Fig. 3).
#pragma once

#include <vector>

#include "dashboard/report_data.h"

namespace mmrl::dashboard {

// SPEC 8's Figure 3 checks (checks/spec8.h) on the snapshot of
// ReportData::fig3, each module against the prey kind it specialised in.
struct Figure3Check {
  bool available = false;
  std::vector<int> kind_of_module;   // from the run's specialisation
  std::vector<int> prediction_peak;  // argmax cell of each module's prediction map
  std::vector<double> peak_mass;     // the map's value there
  std::vector<bool> peak_at;         // peak at (2,1) + p_kind, whatever its mass
  std::vector<bool> peak_ok;         // peak at (2,1) + p_kind and mass >= 0.9
  std::vector<int> value_top5;       // how many of V_i's 5 highest cells are one-step catches
  std::vector<bool> value_ok;        // all 5: top-5 cells of V_i = {h - p_kind}
};
Figure3Check CheckFigure3(const ReportData& data);
// The same checks on any run's value/prediction snapshot arrays.
Figure3Check CheckFigure3Maps(const ReportData& data, int run,
                              const std::vector<SnapshotArray>& arrays);

}  // namespace mmrl::dashboard
