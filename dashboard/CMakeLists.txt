# dashboard/: the report library behind `mmrl report` (client/report_command.cc):
# the static HTML report generated from a results database. The chart
# libraries are npm packages pinned in the repository root's package.json /
# package-lock.json (`npm ci`), embedded at build time.
set(MMRL_NODE_MODULES "${PROJECT_SOURCE_DIR}/node_modules" CACHE PATH
    "node_modules holding vega, vega-lite and vega-embed (npm ci in the repository root)")
set(vega_files
  ${MMRL_NODE_MODULES}/vega/build/vega.min.js
  ${MMRL_NODE_MODULES}/vega-lite/build/vega-lite.min.js
  ${MMRL_NODE_MODULES}/vega-embed/build/vega-embed.min.js)
foreach(f IN LISTS vega_files)
  if(NOT EXISTS ${f})
    message(FATAL_ERROR "${f} is missing: run `npm ci` in ${PROJECT_SOURCE_DIR} "
                        "(scripts/build.sh does this)")
  endif()
endforeach()
# Versions from the installed packages, so the report states what it inlines.
set(vega_versions)
foreach(pkg vega vega-lite vega-embed)
  file(READ ${MMRL_NODE_MODULES}/${pkg}/package.json pkg_json)
  string(JSON v GET "${pkg_json}" version)
  list(APPEND vega_versions ${v})
endforeach()
list(GET vega_versions 0 vega_v)
list(GET vega_versions 1 vega_lite_v)
list(GET vega_versions 2 vega_embed_v)

add_executable(mmrl_embed_assets embed_assets.cc)
target_link_libraries(mmrl_embed_assets PRIVATE mmrl_flags)
set_target_properties(mmrl_embed_assets PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
set(assets_cc ${CMAKE_CURRENT_BINARY_DIR}/chart_assets.cc)
add_custom_command(
  OUTPUT ${assets_cc}
  COMMAND mmrl_embed_assets ${assets_cc}
    vega ${vega_v} ${MMRL_NODE_MODULES}/vega/build/vega.min.js
    vega-lite ${vega_lite_v} ${MMRL_NODE_MODULES}/vega-lite/build/vega-lite.min.js
    vega-embed ${vega_embed_v} ${MMRL_NODE_MODULES}/vega-embed/build/vega-embed.min.js
  DEPENDS mmrl_embed_assets ${vega_files}
  COMMENT "Embedding the Vega, Vega-Lite and vega-embed builds")

# Generated code: compiled without the project's warning flags (-Wpedantic
# would flag the long string literals).
add_library(mmrl_chart_assets STATIC ${assets_cc})
target_include_directories(mmrl_chart_assets PRIVATE ${PROJECT_SOURCE_DIR})

# One file per section of the page (sections/*.cc, listed in report.cc).
add_library(mmrl_dashboard STATIC
  analysis.cc
  claims_view.cc
  html.cc
  page.cc
  pendulum_optimum.cc
  report.cc
  report_data.cc
  sections/fig2.cc
  sections/fig3.cc
  sections/fig4.cc
  sections/fig5_6.cc
  sections/fig7.cc
  sections/fig8.cc
  sections/pendulum.cc
  sections/robustness.cc
  sections/search.cc
  sections/seeds.cc
  sections/sensitivity.cc
  sections/sweep_claims.cc
  snapshot_json.cc
  stats.cc)
target_link_libraries(mmrl_dashboard
  PUBLIC mmrl_core mmrl_checks mmrl_store mmrl_claims absl::status absl::statusor
  PRIVATE mmrl_chart_assets mmrl_runner mmrl_base absl::str_format Threads::Threads
  mmrl_flags)
