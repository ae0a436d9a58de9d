# core/: environments and agents. Depends on Eigen and the standard library only.
add_library(mmrl_core STATIC
  hunting/cql.cc
  hunting/mmrl_kernels.cc
  hunting/flat_q.cc
  hunting/hunting_env.cc
  hunting/mmrl_discrete.cc
  hunting/optimum.cc
  hunting/oracle_q.cc
  hunting/specialisation.cc
  pendulum/pendulum_env.cc
  pendulum/actor_critic.cc
  pendulum/learner.cc
  pendulum/mlqc.cc
  pendulum/optimum.cc
  pendulum/riccati.cc)
target_link_libraries(mmrl_core PUBLIC Eigen3::Eigen PRIVATE mmrl_flags)
target_include_directories(mmrl_core PUBLIC ${PROJECT_SOURCE_DIR})
