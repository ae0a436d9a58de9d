# checks/: SPEC 8's acceptance checks (the bands of Figures 3, 5-8) and the
# snapshot layouts they read, shared by the experiment tests
# (tests/experiments/) and the report (dashboard/). Depends on core only.
add_library(mmrl_checks STATIC
  mlqc_model.cc
  spec8.cc)
target_link_libraries(mmrl_checks PUBLIC mmrl_core PRIVATE mmrl_flags)
