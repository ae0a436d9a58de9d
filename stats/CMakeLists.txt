# stats/: anytime-valid confidence sequences and claim decisions (Robbins's
# beta-binomial mixture, betting and empirical-Bernstein CSs for bounded
# means, seed-paired comparisons, Holm). base/'s Abseil and the standard
# library only.
add_library(mmrl_stats STATIC
  bernoulli_cs.cc
  betting_cs.cc
  decisions.cc
  empirical_bernstein_cs.cc
  paired.cc)
target_link_libraries(mmrl_stats PUBLIC absl::status absl::statusor PRIVATE absl::strings mmrl_flags)
target_include_directories(mmrl_stats PUBLIC ${PROJECT_SOURCE_DIR})
