// Figure 2 of the report (sections/fig2.cc): the hunting task's learning
// curves of flat Q, CQ-L and MMRL, the optimum, and their scorecard rows
// (SPEC 8, Fig. 2, and Sec. 4.1's specialisation).
#pragma once

#include "dashboard/report_data.h"

namespace mmrl::dashboard {

// The group of each paper agent that Figure 2 shows: hunting, the default
// configuration (Group::is_default: its stored resolved configuration is the
// default, whatever its run key says), most seeds, then 5000 trials, then
// most trials. -1 where there is none.
struct Figure2Groups {
  int flat_q = -1, cql = -1, mmrl = -1;
  int oracle_q = -1;  // Q-learning told the prey kind (core/hunting/oracle_q.h): context only
};
Figure2Groups PickFigure2Groups(const ReportData& data);

}  // namespace mmrl::dashboard
