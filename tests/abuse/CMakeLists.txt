# The abuse suite of issue 10 (label "abuse", also in "integration"): a client
# of the farm of its own (abuse_client, raw gRPC stubs) replays the issue's
# attacks against a real mmrl-coordinator while an honest mmrl-worker runs a
# sweep beside it; abuse_suite.sh checks the refusal codes, the coordinator's
# memory from /proc and that the honest results equal `mmrl run-sweep`'s.
add_executable(abuse_client abuse_client.cc abuse_rpc.cc commit_attacks.cc lease_attacks.cc
  submit_attacks.cc)
target_link_libraries(abuse_client PRIVATE mmrl_farm_common mmrl_farm_proto mmrl_runner mmrl_base
  absl::strings mmrl_flags)

add_test(NAME abuse_suite
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/abuse_suite.sh ${PROJECT_BINARY_DIR}/bin)
set_tests_properties(abuse_suite PROPERTIES LABELS "abuse;integration" TIMEOUT 600)

# Items 5 and 6 of the issue are scenarios of the integration script; `ctest
# -L abuse` runs them again from there (not labelled "integration", where
# farm_integration already runs them).
add_test(NAME abuse_stop_scenarios
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/../integration/farm_integration.sh
    ${PROJECT_BINARY_DIR}/bin local-fails sigterm)
set_tests_properties(abuse_stop_scenarios PROPERTIES LABELS abuse TIMEOUT 600)
